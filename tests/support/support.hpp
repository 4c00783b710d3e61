#pragma once
/// \file
/// Helpers shared by the tests: where data and scratch space are, synthetic GeoTIFFs,
/// an independent evaluator of a TIN, and running the real `runout` binary.

#include <array>
#include <chrono>
#include <filesystem>
#include <functional>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "runout/core/triangle_mesh.hpp"
#include "runout/io/raster.hpp"

namespace runout::test {

/// A file of the bundled data folder (`data/` in the repository).
std::filesystem::path data_path(const std::string& relative);
/// A file of the repository (for checks on docs/).
std::filesystem::path source_path(const std::string& relative);
/// A fresh, empty scratch folder for one test, under the build tree.
std::filesystem::path temp_path(const std::string& name);

/// Writes a Float32 GeoTIFF whose cell (c, r) holds `height(x, y)` at its centre (world
/// coordinates), with CRS `epsg` (0: none) and NoData `nodata` where `is_nodata(x, y)`.
void write_test_geotiff(const std::filesystem::path& path, const io::GridGeometry& grid, int epsg,
                        const std::function<double(double, double)>& height,
                        const std::function<bool(double, double)>& is_nodata = {});

/// A TIN over a regular grid of (columns + 1) x (rows + 1) vertices, spacing `step` [m],
/// local corner (x0, y0), heights `height(local x, local y)`, world origin `origin`, CRS `epsg`.
TriangleMesh grid_mesh(double x0, double y0, int columns, int rows, double step,
                       const std::function<double(double, double)>& height, const std::array<double, 3>& origin, int epsg);

/// Evaluates a TIN at arbitrary points by brute-force search over a bucket grid of its
/// triangles and barycentric interpolation: deliberately a different algorithm from the
/// library's scan-line rasteriser, so tests check the library against something else.
class TinSampler {
 public:
  explicit TinSampler(const TriangleMesh& mesh);
  /// Height at world (x, y), or nothing outside every triangle.
  std::optional<double> height_at(double x, double y) const;

 private:
  const TriangleMesh& mesh_;
  double min_x_ = 0, min_y_ = 0, bucket_ = 1;
  int columns_ = 1, rows_ = 1;
  std::vector<std::vector<std::uint32_t>> buckets_;
};

/// Result of running a command.
struct CommandResult {
  int exit_code = -1;
  std::string output;  ///< stdout
  std::string errors;  ///< stderr
};

/// Runs the built `runout` binary with `arguments` (shell-quoted here); exit_code is -1 if
/// a signal ended it. With `file_size_limit_bytes`, no file it writes may grow beyond that
/// (RLIMIT_FSIZE, with SIGXFSZ ignored): its writes then fail as on a full disk, with EFBIG.
CommandResult run_runout(const std::vector<std::string>& arguments, std::optional<std::uintmax_t> file_size_limit_bytes = std::nullopt);

/// Starts `runout` with `arguments`, kills it with SIGKILL once `marker` exists (plus a
/// pause, so the kill lands at an arbitrary point of the stepping), and returns whether it
/// was killed before finishing.
bool kill_when_exists(const std::vector<std::string>& arguments, const std::filesystem::path& marker, std::chrono::milliseconds pause);

/// Runs the binary and expects the project's input-error contract: exit code 2, exactly one
/// line on stderr containing every one of `fragments`, and no `output` left behind.
void expect_input_error(const std::vector<std::string>& arguments, const std::vector<std::string>& fragments,
                        const std::filesystem::path& output);

}  // namespace runout::test
