#include "support.hpp"

#include <fcntl.h>
#include <gdal_priv.h>
#include <ogr_spatialref.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <thread>

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "runout/io/crs.hpp"
#include "runout_test_config.hpp"

namespace runout::test {

namespace fs = std::filesystem;

fs::path data_path(const std::string& relative) { return fs::path(RUNOUT_TEST_DATA_DIR) / relative; }

fs::path source_path(const std::string& relative) { return fs::path(RUNOUT_SOURCE_DIR) / relative; }

fs::path temp_path(const std::string& name) {
  const fs::path path = fs::path(RUNOUT_TEST_TEMP_DIR) / name;
  fs::remove_all(path);
  fs::create_directories(path);
  return path;
}

void write_test_geotiff(const fs::path& path, const io::GridGeometry& grid, int epsg,
                        const std::function<double(double, double)>& height,
                        const std::function<bool(double, double)>& is_nodata) {
  io::initialise_gdal();
  GDALDriver* driver = GetGDALDriverManager()->GetDriverByName("GTiff");
  GDALDataset* dataset = driver->Create(path.c_str(), grid.columns, grid.rows, 1, GDT_Float32, nullptr);
  if (dataset == nullptr) throw std::runtime_error("cannot create " + path.string());
  double transform[6] = {grid.origin_x, grid.cell_width, 0.0, grid.origin_y, 0.0, -grid.cell_height};
  dataset->SetGeoTransform(transform);
  if (epsg != 0) {
    OGRSpatialReference reference;
    reference.importFromEPSG(epsg);
    dataset->SetSpatialRef(&reference);
  }
  constexpr float kNodata = -32768.0f;
  std::vector<float> values(grid.cell_count());
  for (int r = 0; r < grid.rows; ++r) {
    for (int c = 0; c < grid.columns; ++c) {
      const double x = grid.centre_x(c), y = grid.centre_y(r);
      values[grid.index(c, r)] = (is_nodata && is_nodata(x, y)) ? kNodata : static_cast<float>(height(x, y));
    }
  }
  GDALRasterBand* band = dataset->GetRasterBand(1);
  band->SetNoDataValue(kNodata);
  if (band->RasterIO(GF_Write, 0, 0, grid.columns, grid.rows, values.data(), grid.columns, grid.rows, GDT_Float32, 0, 0) != CE_None)
    throw std::runtime_error("cannot write " + path.string());
  GDALClose(dataset);
}

TriangleMesh grid_mesh(double x0, double y0, int columns, int rows, double step,
                       const std::function<double(double, double)>& height, const std::array<double, 3>& origin, int epsg) {
  TriangleMesh mesh;
  mesh.origin = origin;
  mesh.crs_wkt = io::crs_wkt_from_epsg(epsg);
  for (int j = 0; j <= rows; ++j)
    for (int i = 0; i <= columns; ++i) {
      const double x = x0 + i * step, y = y0 + j * step;
      mesh.vertices.push_back({x, y, height(x, y)});
      mesh.vertex_source.push_back(0);
    }
  const auto id = [&](int i, int j) { return static_cast<std::uint32_t>(j * (columns + 1) + i); };
  for (int j = 0; j < rows; ++j)
    for (int i = 0; i < columns; ++i) {
      mesh.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      mesh.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  return mesh;
}

TinSampler::TinSampler(const TriangleMesh& mesh) : mesh_(mesh) {
  double max_x = -INFINITY, max_y = -INFINITY;
  min_x_ = INFINITY;
  min_y_ = INFINITY;
  for (const auto& v : mesh.vertices) {
    min_x_ = std::min(min_x_, v[0]);
    min_y_ = std::min(min_y_, v[1]);
    max_x = std::max(max_x, v[0]);
    max_y = std::max(max_y, v[1]);
  }
  const double extent = std::max(max_x - min_x_, max_y - min_y_);
  const double count = std::max<double>(1.0, std::sqrt(static_cast<double>(mesh.triangles.size())));
  bucket_ = std::max(extent / count, 1e-6);
  columns_ = static_cast<int>((max_x - min_x_) / bucket_) + 1;
  rows_ = static_cast<int>((max_y - min_y_) / bucket_) + 1;
  buckets_.resize(static_cast<std::size_t>(columns_) * rows_);
  for (std::uint32_t t = 0; t < mesh.triangles.size(); ++t) {
    double lo_x = INFINITY, lo_y = INFINITY, hi_x = -INFINITY, hi_y = -INFINITY;
    for (const auto index : mesh.triangles[t]) {
      lo_x = std::min(lo_x, mesh.vertices[index][0]);
      hi_x = std::max(hi_x, mesh.vertices[index][0]);
      lo_y = std::min(lo_y, mesh.vertices[index][1]);
      hi_y = std::max(hi_y, mesh.vertices[index][1]);
    }
    for (int i = static_cast<int>((lo_x - min_x_) / bucket_); i <= std::min(columns_ - 1, static_cast<int>((hi_x - min_x_) / bucket_)); ++i)
      for (int j = static_cast<int>((lo_y - min_y_) / bucket_); j <= std::min(rows_ - 1, static_cast<int>((hi_y - min_y_) / bucket_)); ++j)
        buckets_[static_cast<std::size_t>(j) * columns_ + i].push_back(t);
  }
}

std::optional<double> TinSampler::height_at(double world_x, double world_y) const {
  const double x = world_x - mesh_.origin[0], y = world_y - mesh_.origin[1];
  const int i = static_cast<int>(std::floor((x - min_x_) / bucket_));
  const int j = static_cast<int>(std::floor((y - min_y_) / bucket_));
  std::optional<double> best;
  double best_slack = -INFINITY;
  for (int di = -1; di <= 1; ++di) {
    for (int dj = -1; dj <= 1; ++dj) {
      const int bi = i + di, bj = j + dj;
      if (bi < 0 || bj < 0 || bi >= columns_ || bj >= rows_) continue;
      for (const auto t : buckets_[static_cast<std::size_t>(bj) * columns_ + bi]) {
        const auto& a = mesh_.vertices[mesh_.triangles[t][0]];
        const auto& b = mesh_.vertices[mesh_.triangles[t][1]];
        const auto& c = mesh_.vertices[mesh_.triangles[t][2]];
        const double det = (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]);
        const double l1 = ((x - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (y - a[1])) / det;
        const double l2 = ((b[0] - a[0]) * (y - a[1]) - (x - a[0]) * (b[1] - a[1])) / det;
        const double l0 = 1.0 - l1 - l2;
        const double slack = std::min({l0, l1, l2});  // >= 0 inside
        if (slack > best_slack) {
          best_slack = slack;
          best = l0 * a[2] + l1 * b[2] + l2 * c[2];
        }
      }
    }
  }
  if (best_slack < -1e-9) return std::nullopt;
  return best;
}

bool kill_when_exists(const std::vector<std::string>& arguments, const std::filesystem::path& marker, std::chrono::milliseconds pause) {
  const pid_t child = fork();
  if (child == 0) {
    std::vector<char*> argv;
    std::string binary = RUNOUT_BINARY;
    argv.push_back(binary.data());
    std::vector<std::string> copies = arguments;
    for (auto& argument : copies) argv.push_back(argument.data());
    argv.push_back(nullptr);
    const int quiet = ::open("/dev/null", O_WRONLY);
    dup2(quiet, 2);
    execv(binary.c_str(), argv.data());
    _exit(127);
  }
  int status = 0;
  while (waitpid(child, &status, WNOHANG) == 0) {
    if (fs::exists(marker)) {
      std::this_thread::sleep_for(pause);
      kill(child, SIGKILL);
      waitpid(child, &status, 0);
      return WIFSIGNALED(status);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return false;
}

CommandResult run_runout(const std::vector<std::string>& arguments, std::optional<std::uintmax_t> file_size_limit_bytes) {
  static std::atomic<int> counter{0};
  const fs::path scratch = fs::path(RUNOUT_TEST_TEMP_DIR) / ("command-" + std::to_string(::getpid()) + "-" + std::to_string(counter++));
  fs::create_directories(scratch.parent_path());
  std::string command = "'" RUNOUT_BINARY "'";
  for (const auto& argument : arguments) {
    std::string quoted = "'";
    for (char ch : argument) quoted += ch == '\'' ? std::string("'\\''") : std::string(1, ch);
    command += " " + quoted + "'";
  }
  command += " > '" + scratch.string() + ".out' 2> '" + scratch.string() + ".err' < /dev/null";
  int status = 0;
  if (!file_size_limit_bytes) {
    status = std::system(command.c_str());
  } else {
    const pid_t child = fork();
    if (child == 0) {
      const rlimit limit{static_cast<rlim_t>(*file_size_limit_bytes), static_cast<rlim_t>(*file_size_limit_bytes)};
      setrlimit(RLIMIT_FSIZE, &limit);
      signal(SIGXFSZ, SIG_IGN);  // a write beyond the limit then fails with EFBIG instead of killing
      execl("/bin/sh", "sh", "-c", command.c_str(), static_cast<char*>(nullptr));
      _exit(127);
    }
    waitpid(child, &status, 0);
  }
  CommandResult result;
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  const auto slurp = [](const fs::path& path) {
    std::ifstream stream(path);
    std::stringstream text;
    text << stream.rdbuf();
    return text.str();
  };
  result.output = slurp(scratch.string() + ".out");
  result.errors = slurp(scratch.string() + ".err");
  fs::remove(scratch.string() + ".out");
  fs::remove(scratch.string() + ".err");
  return result;
}

void expect_input_error(const std::vector<std::string>& arguments, const std::vector<std::string>& fragments,
                        const fs::path& output) {
  const auto result = run_runout(arguments);
  EXPECT_EQ(result.exit_code, 2) << result.errors;
  EXPECT_EQ(std::count(result.errors.begin(), result.errors.end(), '\n'), 1) << result.errors;
  for (const auto& fragment : fragments) EXPECT_NE(result.errors.find(fragment), std::string::npos) << result.errors;
  EXPECT_FALSE(fs::exists(output)) << "output left behind";
}

}  // namespace runout::test
