#!/usr/bin/env bash
# The battery of bad, extreme and interrupted runs (docs/stages/*.md, "Errors"), as a script
# CTest runs (test `battery`): each case runs the real binary and checks the contract. An input
# error exits 2 with one line on stderr naming the file or key and the problem, and leaves no
# output. A failed write exits 1 with one line naming the file and the cause, and leaves no
# staged file. Inputs are made here from the site stage's rasters: corrupt, truncated and
# text-as-GeoTIFF rasters, a CRS in degrees, absurd numbers (1e308, 1e-300, 1e999), JSON nested
# 100000 deep, $include cycles, duplicate sweep labels, unknown placeholders, particles of
# another terrain, a GeoJSON in degrees holding projected numbers, and a full disk as a
# file-size limit. The kill-and-resume cases are C++ tests (runout_kill_test.cpp and others),
# which compare the particles bit for bit.
#   tests/battery.sh RUNOUT_BINARY SCRATCH_FOLDER
set -uo pipefail
runout=$1
work=$2
materials=$(cd "$(dirname "$0")/.." && pwd)/data/materials/shenzhen_landfill.json
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1
failures=0
cases=0

# expect EXIT FRAGMENT OUTPUT -- COMMAND...: the command exits EXIT with exactly one line on
# stderr that holds FRAGMENT, and OUTPUT (a folder or file) does not exist afterwards.
expect() {
  local exit_wanted=$1 fragment=$2 output=$3
  shift 4
  cases=$((cases + 1))
  rm -rf "$output"
  "$@" > stdout.txt 2> stderr.txt
  local got=$?
  local lines
  lines=$(wc -l < stderr.txt)
  local why=""
  [[ $got -eq $exit_wanted ]] || why="exit $got, wanted $exit_wanted"
  [[ -z $why && $lines -ne 1 ]] && why="$lines lines on stderr"
  [[ -z $why ]] && ! grep -qF -- "$fragment" stderr.txt && why="no '$fragment' in the message"
  [[ -z $why && -e $output ]] && why="$output was left behind"
  if [[ -n $why ]]; then
    failures=$((failures + 1))
    echo "FAIL: $* -> $why"
    sed 's/^/    /' stderr.txt | head -5
  fi
}

# Inputs that work, at the coarsest (the site at 50 m, particles at 50 m).
"$runout" site --cell-size-m 50 -o site > /dev/null 2>&1 || { echo "setup: site failed"; exit 1; }
"$runout" terrain --dem site/bedrock.tif --tolerance-m 2 -o terrain > /dev/null 2>&1 || { echo "setup: terrain failed"; exit 1; }
table="[$(cat "$materials")]"
"$runout" fill --terrain terrain/terrain.h5 --thickness site/fill_thickness.tif --dx-m 50 --materials "$table" -o fill > /dev/null 2>&1 ||
  { echo "setup: fill failed"; exit 1; }
"$runout" terrain --dem site/bedrock.tif --tolerance-m 2 --target-epsg 32650 -o terrain_utm50 > /dev/null 2>&1 ||
  { echo "setup: terrain in UTM 50N failed"; exit 1; }
printf '{"particles": "fill/particles.h5", "terrain": "terrain/terrain.h5", "end_time_s": 1.0}\n' > simulate.json
sed 's|terrain/terrain.h5|terrain_utm50/terrain.h5|' simulate.json > simulate_other_terrain.json

# Rasters that are not what they claim.
printf 'not a raster' > text.tif
head -c $(( $(wc -c < site/bedrock.tif) / 2 )) site/bedrock.tif > truncated.tif  # half: past the header (CRS, metadata), into the tiles
cp site/bedrock.tif corrupt.tif && dd if=/dev/zero of=corrupt.tif bs=1 seek=8 count=400 conv=notrunc 2> /dev/null
expect 2 "dem 'text.tif': not a raster" out -- "$runout" terrain --dem text.tif -o out
expect 2 "dem 'truncated.tif': cannot read band 1" out -- "$runout" terrain --dem truncated.tif -o out
expect 2 "dem 'corrupt.tif': not a raster" out -- "$runout" terrain --dem corrupt.tif -o out
expect 2 "dem 'missing.tif'" out -- "$runout" terrain --dem missing.tif -o out
# Units and CRS.
expect 2 "EPSG:4326 'WGS 84' is in degrees" out -- "$runout" terrain --dem site/bedrock.tif --target-epsg 4326 -o out
expect 2 "particles 'fill/particles.h5'" out -- "$runout" simulate -c simulate_other_terrain.json -o out
# Absurd numbers.
expect 2 "wider than the source's plan extent" out -- "$runout" fill --terrain terrain/terrain.h5 --thickness site/fill_thickness.tif \
  --dx-m 1e308 --materials "$table" -o out
expect 2 "/end_time_s: 1e+308 s" out -- "$runout" simulate -c simulate.json --set end_time_s=1e308 -o out
expect 2 "more than 1e+09 can finish" out -- "$runout" simulate -c simulate.json --set cfl=1e-300 -o out
expect 2 "'1e999' is not a finite number" out -- "$runout" simulate -c simulate.json --set end_time_s=1e999 -o out
expect 2 "at most 1e+05" out -- "$runout" simulate -c simulate.json --set snapshot_interval_s=1e-9 -o out
expect 2 "/domain_min_m: -1e+308 m lies more than 1000 km from the local origin" out -- "$runout" simulate -c simulate.json --set 'domain_min_m=[-1e308,-1e308,-1e308]' \
  --set 'domain_max_m=[1e308,1e308,1e308]' -o out
expect 2 "tolerance_m" out -- "$runout" terrain --dem site/bedrock.tif --tolerance-m -1 -o out

# Pipelines: deep nesting, overflow, include cycles, duplicate labels, unknown placeholders.
head -c 100000 /dev/zero | tr '\0' '[' > deep.json
expect 2 "'deep.json': nested deeper than" run -- "$runout" pipeline validate deep.json
printf '{"name": "x", "output": "run", "stages": [{"name": "site", "stage": "site", "options": {"cell_size_m": 1e999}}]}\n' > overflow.json
expect 2 "'overflow.json'" run -- "$runout" pipeline validate overflow.json
printf '{"$include": "cycle_b.json"}\n' > cycle_a.json
printf '{"$include": "cycle_a.json"}\n' > cycle_b.json
printf '{"name": "x", "output": "run", "stages": [{"name": "site", "stage": "site", "options": {"$include": "cycle_a.json"}}]}\n' > cycle.json
expect 2 "cycle" run -- "$runout" pipeline validate cycle.json
cat > labels.json <<JSON
{"name": "x", "output": "run", "stages": [
  {"name": "site", "stage": "site", "options": {"cell_size_m": 50}},
  {"name": "sweep", "stage": "sweep", "options": {"stages": ["site"], "cases": [
     {"label": "a", "set": {"site.cell_size_m": 40}}, {"label": "a", "set": {"site.cell_size_m": 60}}]}}]}
JSON
expect 2 "label" run -- "$runout" pipeline validate labels.json
printf '{"name": "x", "output": "run", "stages": [{"name": "terrain", "stage": "terrain", "options": {"dem": "{nowhere}/bedrock.tif"}}]}\n' > placeholder.json
expect 2 "{nowhere}" run -- "$runout" pipeline validate placeholder.json
expect 2 "nested deeper than" run -- "$runout" pipeline validate labels.json --set "site.cell_size_m=$(head -c 1000 /dev/zero | tr '\0' '[')"

# A GeoJSON in degrees (no crs member) holding UTM numbers.
# (runout's own GeoJSON is RFC 7946 WGS 84: this one is written by hand, as a careless export would.)
cat > no_crs.geojson <<'JSON'
{"type": "FeatureCollection", "features": [{"type": "Feature", "properties": {},
 "geometry": {"type": "Polygon", "coordinates": [[[806000, 2513000], [806500, 2513000], [806500, 2513500], [806000, 2513000]]]}}]}
JSON
expect 2 "no_crs.geojson" out -- "$runout" fill --terrain terrain/terrain.h5 --thickness site/fill_thickness.tif --dx-m 50 --materials "$table" \
  --source-polygon no_crs.geojson -o out

# A full disk, as a file-size limit of 8 kB (every write beyond it fails with EFBIG).
cases=$((cases + 1))
(trap '' XFSZ; ulimit -f 8; exec "$runout" terrain --dem site/bedrock.tif --tolerance-m 2 -o full) > stdout.txt 2> stderr.txt
got=$?
if [[ $got -ne 1 ]] || ! grep -q "cannot write it (File too large)" stderr.txt || [[ $(grep -c "error\|failed" stderr.txt) -ne 1 ]] ||
   [[ -n $(find full -name '*partial*' 2> /dev/null) ]]; then
  failures=$((failures + 1))
  echo "FAIL: terrain under an 8 kB file-size limit -> exit $got"
  sed 's/^/    /' stderr.txt | head -5
fi

# Never lose a user's file (docs/architecture.md, "Ownership"). Each case checks the exit code,
# the one line and the bytes of every user file before and after.
# check NAME CONDITION-COMMAND...: counts a case that fails when the command fails.
check() {
  local name=$1
  shift
  cases=$((cases + 1))
  if ! "$@"; then
    failures=$((failures + 1))
    echo "FAIL: $name"
    sed 's/^/    /' stderr.txt | head -5
  fi
}
# fingerprint FILES...: their content digests, to compare before and after.
fingerprint() { md5sum "$@" 2> /dev/null; }
one_line_with() { [[ $(wc -l < stderr.txt) -eq 1 ]] && grep -qF -- "$1" stderr.txt; }

# A stage publishing into the folder of another keeps that stage's files, its own inputs first.
rm -rf shared && "$runout" site --cell-size-m 50 -o shared > /dev/null 2>&1
before=$(fingerprint shared/bedrock.tif shared/fill_thickness.tif)
"$runout" terrain --dem shared/bedrock.tif --tolerance-m 2 -o shared > stdout.txt 2> stderr.txt
check "terrain into the site's folder keeps the site's rasters" test $? -eq 0 -a "$(fingerprint shared/bedrock.tif shared/fill_thickness.tif)" = "$before"
before=$(fingerprint shared/terrain.h5)
(cd shared && "$runout" fill --terrain terrain.h5 --thickness fill_thickness.tif --dx-m 50 --materials "$table" -o .) > stdout.txt 2> stderr.txt
check "fill into the terrain's folder keeps terrain.h5" test $? -eq 0 -a "$(fingerprint shared/terrain.h5)" = "$before" -a -f shared/particles.h5
rm -rf sim1 && "$runout" --threads 1 simulate -c simulate.json -o sim1 > /dev/null 2>&1
before=$(fingerprint sim1/final_particles.h5 sim1/energy.csv sim1/simulate.json sim1/snapshots.pvd)
"$runout" post --simulate sim1 --particles fill/particles.h5 --terrain terrain/terrain.h5 -o sim1 > stdout.txt 2> stderr.txt
check "post into the run's folder keeps the run" test $? -eq 0 -a -f sim1/post.json -a \
  "$(fingerprint sim1/final_particles.h5 sim1/energy.csv sim1/simulate.json sim1/snapshots.pvd)" = "$before"
# A folder with a user's files is refused (one line naming a file), and shared only when told.
rm -rf mine && mkdir mine && echo "my notes" > mine/readme.txt && cp site/bedrock.tif mine/my_dem.tif
before=$(fingerprint mine/readme.txt mine/my_dem.tif)
"$runout" terrain --dem mine/my_dem.tif --tolerance-m 2 -o mine > stdout.txt 2> stderr.txt
check "a folder with a user's files is refused" test $? -eq 2
check "... in one line naming one" one_line_with "output 'mine': holds 'my_dem.tif' and 1 other files, which runout did not write"
"$runout" --share-folder terrain --dem mine/my_dem.tif --tolerance-m 2 -o mine > stdout.txt 2> stderr.txt
check "--share-folder writes beside a user's files" test $? -eq 0 -a -f mine/terrain.h5 -a "$(fingerprint mine/readme.txt mine/my_dem.tif)" = "$before"
# A pipeline keeps a user's files in a stage folder, with --force too, and its own file.
cat > small.json <<JSON
{"name": "small", "output": "small_run", "stages": [
  {"name": "site", "stage": "site", "options": {"cell_size_m": 50}},
  {"name": "terrain", "stage": "terrain", "options": {"dem": "{site}/bedrock.tif", "tolerance_m": 2}}]}
JSON
rm -rf mydata && mkdir -p mydata/terrain && echo "field notes" > mydata/terrain/field_notes.txt
before=$(fingerprint mydata/terrain/field_notes.txt)
"$runout" pipeline run small.json -o mydata --force > stdout.txt 2> stderr.txt
check "a pipeline refuses a stage folder with a user's file" test $? -eq 2 -a "$(fingerprint mydata/terrain/field_notes.txt)" = "$before"
check "... in one line naming it" one_line_with "holds 'field_notes.txt'"
rm -rf mine_run && mkdir mine_run && printf '{"name": "mine", "output": "mine_run", "stages": [{"name": "site", "stage": "site", "options": {"cell_size_m": 50}}]}\n' > mine_run/pipeline.json
before=$(fingerprint mine_run/pipeline.json)
"$runout" pipeline run mine_run/pipeline.json > stdout.txt 2> stderr.txt
check "a pipeline file in its own run folder is never replaced" test $? -eq 2 -a "$(fingerprint mine_run/pipeline.json)" = "$before"
check "... in one line" one_line_with "is the pipeline.json this run writes into its run folder"
"$runout" pipeline run small.json > stdout.txt 2> stderr.txt && "$runout" pipeline run small.json --set terrain.tolerance_m=3 > stdout.txt 2> stderr.txt
check "a pipeline reruns a changed stage into its own folder" test $? -eq 0 -a -f small_run/terrain/terrain.h5 -a -f small_run/report.md
# A run folder of a release before per-owner manifests (one .runout-outputs per stage folder, the
# pipeline's own files listed nowhere) is the pipeline's still: rerun, it reuses every stage.
for stage in site terrain; do mv "small_run/$stage/.runout-outputs.$stage" "small_run/$stage/.runout-outputs"; done
find small_run -name '.runout-outputs.pipeline*' -delete
"$runout" pipeline run small.json --set terrain.tolerance_m=3 > stdout.txt 2> stderr.txt
check "an earlier release's run folder is reused" test $? -eq 0 -a "$(grep -c 'unchanged since its last run, reused' stderr.txt)" -eq 2

# Labels that leave their folder or share one.
for label in '..' '.' '' '../up' 'sweep.csv'; do
  printf '{"name": "x", "output": "run", "stages": [{"name": "site", "stage": "site", "options": {"cell_size_m": 50}},
    {"name": "sweep", "stage": "sweep", "options": {"stages": ["site"], "cases": [{"label": "%s", "set": {"site.cell_size_m": 40}}]}}]}\n' "$label" > label.json
  expect 2 "label" run -- "$runout" pipeline validate label.json
done
# One run at a time per folder: a live holder refuses, a dead one's lock is taken over.
rm -rf locked && mkdir locked
sleep 60 &
holder=$!
printf 'pid %s\nhost %s\nsince now\nholder a test\n' "$holder" "$(cat /proc/sys/kernel/hostname)" > locked/.runout-lock
"$runout" terrain --dem site/bedrock.tif --tolerance-m 2 -o locked > stdout.txt 2> stderr.txt
check "a folder in use is refused" test $? -eq 2
check "... naming its holder" one_line_with "output 'locked': in use by process $holder"
kill "$holder" && wait "$holder" 2> /dev/null
"$runout" terrain --dem site/bedrock.tif --tolerance-m 2 -o locked > stdout.txt 2> stderr.txt
check "a stale lock is taken over" test $? -eq 0 -a ! -e locked/.runout-lock
check "... with a line saying so" grep -qF "took over the stale lock of process $holder" stderr.txt
# Bombs: a raster header of 1e6 x 1e6 cells, a FIFO as an input or a configuration.
printf 'ncols 1000000\nnrows 1000000\nxllcorner 0\nyllcorner 0\ncellsize 1\nNODATA_value -9999\n1 2 3\n' > huge.asc
expect 2 "1000000 x 1000000 cells would need about" out -- "$runout" terrain --dem huge.asc --assign-crs EPSG:32649 -o out
rm -f fifo.tif fifo.json && mkfifo fifo.tif fifo.json
expect 2 "input 'fifo.tif': is not a regular file" out -- timeout -k 5 20 "$runout" terrain --dem fifo.tif -o out
expect 2 "'fifo.json': is not a regular file" out -- timeout -k 5 20 "$runout" terrain -c fifo.json -o out
expect 2 "'fifo.json': is not a regular file" run -- timeout -k 5 20 "$runout" pipeline run fifo.json
# A friction zone's bad key is a planning error (--dry-run reads no file), not one after the inputs are read.
expect 2 "/friction_zones/0" out -- "$runout" simulate -c simulate.json --set 'friction_zones=[{"polygon": "zone.gpkg", "basal_friction_deg": 10}]' --dry-run -o out
# --threads within sane bounds, printed readably.
expect 2 "from 0 (all cores) to" out -- "$runout" --threads 2000 terrain --dem site/bedrock.tif -o out
expect 2 "got '-3'" out -- "$runout" --threads -3 terrain --dem site/bedrock.tif -o out
# SIGINT ends a simulation with one line saying what was kept; a changed input then starts over.
rm -rf interrupted fill_copy && cp -r fill fill_copy
sed 's|fill/particles.h5|fill_copy/particles.h5|; s|"end_time_s": 1.0|"end_time_s": 600.0|' simulate.json > simulate_long.json
# signal_when SIGNAL PATTERN COMMAND...: runs COMMAND in the background (stderr to stderr.txt),
# sends SIGNAL once stderr shows PATTERN (or after 10 s), and sets `got` to its exit code.
signal_when() {
  local signal=$1 pattern=$2
  shift 2
  "$@" > stdout.txt 2> stderr.txt &
  local run=$!
  for _ in $(seq 100); do grep -q "$pattern" stderr.txt 2> /dev/null && break; sleep 0.1; done
  kill "-$signal" "$run"
  wait "$run"
  got=$?
}
signal_when INT "simulate:" "$runout" --threads 1 simulate -c simulate_long.json -o interrupted
check "SIGINT ends a run with exit 130" test "$got" -eq 130 -a -f interrupted/.simulate-work/checkpoint.h5 -a ! -e interrupted/.runout-lock
check "... and one line saying how to resume" sh -c "tail -n 1 stderr.txt | grep -qF 'interrupted by SIGINT; the last checkpoint'"
# The particles file at the same path, made again at another spacing.
"$runout" fill --terrain terrain/terrain.h5 --thickness site/fill_thickness.tif --dx-m 60 --materials "$table" -o fill_other > /dev/null 2>&1
cp fill_other/particles.h5 fill_copy/particles.h5
signal_when TERM "starting over\|resuming\|error" "$runout" --threads 1 simulate -c simulate_long.json -o interrupted
check "a changed particles.h5 starts the run over" grep -qF "was made from other input files (particles changed since): starting over" stderr.txt
check "SIGTERM ends a run with exit 143" test "$got" -eq 143

# A pipeline stopped by SIGINT records it in its log, keeps the simulation's checkpoint and
# goes on from it when rerun.
cat > long.json <<JSON
{"name": "long", "output": "long_run", "stages": [
  {"name": "site", "stage": "site", "options": {"cell_size_m": 50}},
  {"name": "terrain", "stage": "terrain", "options": {"dem": "{site}/bedrock.tif", "tolerance_m": 2}},
  {"name": "fill", "stage": "fill", "options": {"terrain": "{terrain}/terrain.h5", "thickness": "{site}/fill_thickness.tif", "dx_m": 50,
   "materials": [$(cat "$materials")]}},
  {"name": "simulate", "stage": "simulate", "options": {"particles": "{fill}/particles.h5", "terrain": "{terrain}/terrain.h5", "end_time_s": 600}}]}
JSON
rm -rf long_run
signal_when INT "simulate: first time step" "$runout" --threads 1 pipeline run long.json
check "SIGINT ends a pipeline with exit 130" test "$got" -eq 130 -a ! -e long_run/.runout-lock -a -f long_run/simulate/.simulate-work/checkpoint.h5
check "... and its log says where" grep -qF "pipeline: stopped: simulate: interrupted by SIGINT" long_run/pipeline.log
signal_when TERM "resuming the run phase" "$runout" --threads 1 pipeline run long.json
check "the rerun resumes the simulation" grep -qF "resuming the run phase" stderr.txt

echo "battery: $cases cases, $failures failed"
[[ $failures -eq 0 ]]
