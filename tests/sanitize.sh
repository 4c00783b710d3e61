#!/usr/bin/env bash
# The sanitizer check of .ci/run: builds the libraries, the unit and fuzz tests and the
# runout program with AddressSanitizer and UndefinedBehaviorSanitizer (-O1, in build-sanitize/),
# runs the unit tests, the fuzz targets (10 s each) and a short scene through every stage.
# Any report fails the run. Leaks are reported too; only those of third-party libraries that
# allocate once per process and never free (fontconfig's caches, say) are suppressed, by
# library name, in tests/sanitize/lsan.supp. Left out, for time: the regression and app
# tests (the short scene stands for them).
set -euo pipefail
cd "$(dirname "$0")/.."
build=build-sanitize
jobs=$(nproc)
# -g1: line tables only, enough for the reports' stack traces and quicker to build than -g; GCC 12 warns
# of maybe-uninitialised std::regex internals under ASan (false positives), so that one is off.
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1" -DCMAKE_CXX_FLAGS="-Wno-maybe-uninitialized" \
  -DRUNOUT_SANITIZE=ON -DRUNOUT_BUILD_BENCHMARKS=OFF > "$build.configure.log"
targets=(runout core_test io_test material_unit_test sph_unit_test fill_unit_test terrain_unit_test post_unit_test site_unit_test fuzz_test)
cmake --build "$build" --parallel "$jobs" --target "${targets[@]}"

export ASAN_OPTIONS=detect_leaks=1:halt_on_error=1:strict_string_checks=1:detect_stack_use_after_return=1
export LSAN_OPTIONS=suppressions=$PWD/tests/sanitize/lsan.supp:print_suppressions=0
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
RUNOUT_FUZZ_SECONDS=${RUNOUT_FUZZ_SECONDS:-10} ctest --test-dir "$build" -L "unit|fuzz" --output-on-failure --parallel "$jobs"
rm -rf "$build/short_scene"
"./$build/apps/runout/runout" --threads "$jobs" pipeline run tests/sanitize/short_scene.json
echo "sanitize: the unit tests, the fuzz targets and the short scene ran clean under ASan and UBSan"
