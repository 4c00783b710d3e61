#pragma once
// Shared by the benchmark programs: run a command as a child process and measure its wall
// time and peak resident memory (wait4's ru_maxrss), so a figure covers a whole stage.

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

namespace runout::bench {

struct ProcessRun {
  int exit_code = -1;
  double wall_s = 0.0;
  double peak_rss_bytes = 0.0;
};

/// Runs `arguments` (argv[0] a path) with stderr to `log`; waits and measures.
inline ProcessRun run_process(const std::vector<std::string>& arguments, const std::filesystem::path& log) {
  const auto start = std::chrono::steady_clock::now();
  const pid_t child = fork();
  if (child == 0) {
    std::vector<char*> argv;
    for (const auto& argument : arguments) argv.push_back(const_cast<char*>(argument.c_str()));
    argv.push_back(nullptr);
    if (std::freopen(log.c_str(), "w", stderr) == nullptr) _exit(127);
    execv(argv[0], argv.data());
    _exit(127);
  }
  int status = 0;
  rusage usage{};
  wait4(child, &status, 0, &usage);
  ProcessRun run;
  run.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  run.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  run.peak_rss_bytes = static_cast<double>(usage.ru_maxrss) * 1024.0;  // ru_maxrss is in KiB on Linux
  return run;
}

}  // namespace runout::bench
