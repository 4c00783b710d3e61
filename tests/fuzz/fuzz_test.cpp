// Fuzz tests with a seeded mutator (tests/fuzz/mutator.hpp): the readers of what users hand
// in, fed mutated copies of real inputs. Each input must either be accepted or be refused with
// one of the project's errors (runout::Error: ConfigError, InputDataError), the contract
// behind "one line, exit code 2"; any other exception is a defect, and a crash or a sanitizer
// report (tests/sanitize.sh) ends the test. Targets:
//   pipeline  - `pipeline validate` on the bundled pipelines (includes, overrides, sweeps, and
//               every stage's option check)
//   contours  - the terrain stage from contour lines alone (GeoJSON with an elevation field)
//   polygons  - the polygon-ring reader on the bundled source and probe outlines
//   raster    - the raster reader's metadata path on an ESRI ASCII grid and a GeoTIFF
// Inputs that once failed are kept in tests/fuzz/regressions/<target>/ and run first, every
// time. Each target runs for RUNOUT_FUZZ_SECONDS (default 3) of wall time; the sequence of
// inputs is fixed by the seed, so a longer run only goes further along it. An input that runs
// for over a minute ends the test as a hang.

#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <iostream>
#include <sstream>
#include <thread>

#include "mutator.hpp"
#include "runout/core/error.hpp"
#include "runout/core/log.hpp"
#include "runout/core/stage.hpp"
#include "runout/io/crs.hpp"
#include "runout/io/raster.hpp"
#include "runout/pipeline/pipeline.hpp"
#include "runout/io/polygons.hpp"
#include "runout/terrain/polygon.hpp"
#include "runout/terrain/terrain_stage.hpp"
#include "support.hpp"

namespace {

namespace fs = std::filesystem;

std::string contents(const fs::path& path) {
  std::ifstream file(path, std::ios::binary);
  std::stringstream text;
  text << file.rdbuf();
  return text.str();
}

double budget_seconds() {
  const char* text = std::getenv("RUNOUT_FUZZ_SECONDS");
  return text != nullptr ? std::atof(text) : 3.0;
}

/// Feeds `target` the regression inputs kept for `name`, then mutations of `seeds` until the
/// budget is spent. `target` reads the file it is given; it may throw runout::Error.
void fuzz(const std::string& name, const std::vector<std::string>& seeds, const std::vector<std::string>& tokens,
          const std::string& extension, const std::function<void(const fs::path&)>& target) {
  ASSERT_FALSE(seeds.empty());
  const fs::path work = runout::test::temp_path("fuzz_" + name);
  const fs::path input = work / ("input" + extension);
  std::cout << "fuzz " << name << ": each input is written to " << input << " before it is read\n";
  std::size_t accepted = 0, refused = 0, runs = 0;
  // A hang is a failure too: a watchdog ends the process when one input runs for over 60 s,
  // the input kept where it was written.
  std::atomic<double> started{0.0};  // [s] on the steady clock; 0 between inputs
  std::atomic<bool> done{false};
  const auto now = [] { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); };
  std::thread watchdog([&] {
    while (!done) {
      const double since = started;
      if (since > 0.0 && now() - since > 60.0) {
        std::cerr << "fuzz " << name << ": an input ran for over 60 s (a hang); it is " << input << "\n";
        std::_Exit(1);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
  });
  const auto feed = [&](const std::string& bytes, const std::string& label) {
    std::ofstream(input, std::ios::binary) << bytes;
    ++runs;
    started = now();
    try {
      target(input);
      ++accepted;
    } catch (const runout::Error&) {
      ++refused;
    } catch (const std::exception& error) {
      const fs::path kept = work / ("failure_" + std::to_string(runs) + extension);
      fs::copy_file(input, kept, fs::copy_options::overwrite_existing);
      ADD_FAILURE() << name << " " << label << ": not a runout error (" << typeid(error).name() << "): " << error.what()
                    << "; input kept as " << kept << " (add it to tests/fuzz/regressions/" << name << "/)";
    }
    started = 0.0;
  };
  const fs::path regressions = runout::test::source_path("tests/fuzz/regressions") / name;
  if (fs::is_directory(regressions))
    for (const auto& entry : fs::directory_iterator(regressions)) feed(contents(entry.path()), entry.path().filename().string());
  runout::test::Mutator mutator(20261216, tokens);
  const auto start = std::chrono::steady_clock::now();
  for (std::size_t k = 0; std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() < budget_seconds(); ++k)
    feed(mutator.mutate(seeds[k % seeds.size()], seeds[(k + 1) % seeds.size()]), "iteration " + std::to_string(k));
  done = true;
  watchdog.join();
  std::cout << "fuzz " << name << ": " << runs << " inputs, " << accepted << " accepted, " << refused << " refused with a runout error\n";
  EXPECT_GT(refused, 0u) << "the mutations should break some inputs";
}

const std::vector<std::string> kJsonTokens = {"{", "}", "[", "]", "\"", ",", ":", "null", "true", "-0", "1e999", "[[[[[[[[", "\"\"",
                                              "\"$include\"", "\"$patch\"", "\"{site}\"", "\"{nowhere}/x\"", "\"stages\"", "\"sweep\"",
                                              "\"options\"", "\"materials\"", "\"\\u0000\"", "\"../../\"", "{\"$include\": \"pipelines\"}"};

/// Runs `body` with the source tree as the working folder (the bundled pipelines name their
/// inputs relative to it).
class InSourceTree {
 public:
  InSourceTree() : previous_(fs::current_path()) { fs::current_path(runout::test::source_path("")); }
  ~InSourceTree() { fs::current_path(previous_); }

 private:
  fs::path previous_;
};

TEST(Fuzz, PipelineValidation) {
  runout::core::StageRegistry registry;
  runout::pipeline::register_all_stages(registry);
  std::vector<std::string> seeds;
  for (const auto& entry : fs::directory_iterator(runout::test::source_path("pipelines"))) seeds.push_back(contents(entry.path()));
  const InSourceTree here;
  fuzz("pipeline", seeds, kJsonTokens, ".json", [&](const fs::path& file) {
    runout::pipeline::PipelineRequest request;
    request.file = file;
    request.output = file.parent_path() / "never_written";
    runout::pipeline::validate_pipeline(request, registry);
  });
}

/// Contour lines of a cone (height 100 m, 2 m fall per 10 m of radius) in UTM 49N, GeoJSON.
std::string cone_contours() {
  std::ostringstream text;
  text.precision(10);
  text << R"({"type": "FeatureCollection", "crs": {"type": "name", "properties": {"name": "urn:ogc:def:crs:EPSG::32649"}}, "features": [)";
  for (int ring = 1; ring <= 4; ++ring) {
    const double radius = 50.0 * ring, height = 100.0 - 10.0 * ring;
    text << (ring > 1 ? "," : "") << R"({"type": "Feature", "properties": {"elevation": )" << height
         << R"(}, "geometry": {"type": "LineString", "coordinates": [)";
    for (int k = 0; k <= 24; ++k) {
      const double angle = 2.0 * 3.141592653589793 * k / 24.0;
      text << (k > 0 ? "," : "") << "[" << 800000.0 + radius * std::cos(angle) << ", " << 2500000.0 + radius * std::sin(angle) << "]";
    }
    text << "]}}";
  }
  text << "]}";
  return text.str();
}

TEST(Fuzz, ContourReader) {
  runout::core::StageRegistry registry;
  runout::terrain::register_stages(registry);
  runout::core::Log log(runout::core::LogLevel::quiet);
  runout::core::RunContext context{log, 1, "fuzz"};
  const fs::path output = runout::test::temp_path("fuzz_contours_out");
  fuzz("contours", {cone_contours()}, kJsonTokens, ".geojson", [&](const fs::path& file) {
    registry.get("terrain").run({{"contours", file.string()}, {"contour_elevation_field", "elevation"}, {"tolerance_m", 1.0},
                                 {"write_raster", false}, {"output", (output / "terrain").string()}},
                                context);
  });
}

TEST(Fuzz, PolygonReader) {
  std::vector<std::string> seeds;
  for (const char* name : {"data/demo/frasse_source.geojson", "data/shenzhen_probes/fill_south_of_lip_crest.geojson"})
    seeds.push_back(contents(runout::test::source_path(name)));
  const std::string utm = runout::io::crs_wkt_from_epsg(32649);
  fuzz("polygons", seeds, kJsonTokens, ".geojson", [&](const fs::path& file) { runout::io::read_polygon_rings(file, "polygon", utm); });
}

TEST(Fuzz, RasterMetadata) {
  // An ESRI ASCII grid (its header is the metadata) with its .prj beside the mutated copy.
  const fs::path grid = runout::test::source_path("data/demo/frasse_dome_thickness.asc");
  const fs::path work = runout::test::temp_path("fuzz_raster");
  fuzz("raster_ascii", {contents(grid)}, {"ncols", "nrows", "xllcorner", "yllcenter", "cellsize", "NODATA_value", "dx", "\n", " ", "-", "nan"},
       ".asc", [&](const fs::path& file) {
         fs::copy_file(grid.parent_path() / "frasse_dome_thickness.prj", file.parent_path() / "input.prj", fs::copy_options::overwrite_existing);
         runout::io::read_elevation_raster(file, "dem", {});
       });
  // A small GeoTIFF: its tags (size, georeferencing, CRS keys, NoData) sit in the first bytes.
  runout::io::GridGeometry geometry;
  geometry.columns = geometry.rows = 8;
  geometry.origin_x = 800000.0;
  geometry.origin_y = 2500000.0;
  geometry.cell_width = geometry.cell_height = 10.0;
  runout::test::write_test_geotiff(work / "seed.tif", geometry, 32649, [](double x, double y) { return 0.01 * (x - 800000.0) + 0.02 * (y - 2500000.0); });
  fuzz("raster_geotiff", {contents(work / "seed.tif")}, {"\x01", "\x00\x00", "\xff\xff\xff\xff", "II*\0", "MM\0*"}, ".tif",
       [&](const fs::path& file) { runout::io::read_elevation_raster(file, "dem", {}); });
}

}  // namespace
