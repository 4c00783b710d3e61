#include "runout/core/files.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <utility>
#include <vector>

#include "runout/core/error.hpp"

namespace runout::core {

namespace {

constexpr std::uint64_t kFnvPrime = 1099511628211ull;

/// Closes a descriptor when it goes out of scope (unless released).
class Descriptor {
 public:
  explicit Descriptor(int fd) : fd_(fd) {}
  ~Descriptor() {
    if (fd_ >= 0) ::close(fd_);
  }
  Descriptor(const Descriptor&) = delete;
  Descriptor& operator=(const Descriptor&) = delete;
  int get() const { return fd_; }
  int release() { return std::exchange(fd_, -1); }

 private:
  int fd_;
};

}  // namespace

void write_file(const std::filesystem::path& path, std::string_view bytes, const std::string& what) {
  const auto fail = [&](int error) {
    std::error_code ignored;
    // Only a file this call made is removed (never a device such as /dev/full).
    if (std::filesystem::is_regular_file(std::filesystem::symlink_status(path, ignored))) std::filesystem::remove(path, ignored);
    throw Error(what + " '" + path.string() + "': cannot write it (" + std::strerror(error) + ")");
  };
  Descriptor file(::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644));
  if (file.get() < 0) throw Error(what + " '" + path.string() + "': cannot create it (" + std::strerror(errno) + ")");
  std::size_t written = 0;
  while (written < bytes.size()) {
    const ssize_t count = ::write(file.get(), bytes.data() + written, bytes.size() - written);
    if (count < 0 && errno == EINTR) continue;
    if (count <= 0) fail(count < 0 ? errno : ENOSPC);
    written += static_cast<std::size_t>(count);
  }
  // The close reports what a network or delayed-allocation file system could not store.
  if (::close(file.release()) != 0) fail(errno);
}

void write_file_whole(const std::filesystem::path& path, std::string_view bytes, const std::string& what) {
  const std::filesystem::path partial = path.string() + ".partial";
  write_file(partial, bytes, what);
  std::error_code code;
  std::filesystem::rename(partial, path, code);
  if (code) {
    std::error_code ignored;
    std::filesystem::remove(partial, ignored);
    throw Error(what + " '" + path.string() + "': cannot write it (" + code.message() + ")");
  }
}

std::string folder_name_for_label(const std::string& label, const std::string& where, const std::vector<std::string>& reserved) {
  std::string shown;  // the label on one line: control characters as \xNN
  for (const char c : label) {
    const auto byte = static_cast<unsigned char>(c);
    char escaped[8];
    std::snprintf(escaped, sizeof escaped, "\\x%02x", byte);
    shown += byte < 0x20 || byte == 0x7f ? std::string(escaped) : std::string(1, c);
  }
  const auto refuse = [&](const std::string& why) { throw ConfigError(where + ": the label '" + shown + "' " + why); };
  if (label.empty()) throw ConfigError(where + ": the label is empty (it names the case's folder)");
  if (label == "." || label == "..") refuse("names a folder that is not the case's own");
  if (label.front() == '.') refuse("starts with a dot (names starting with one are runout's bookkeeping)");
  for (const char c : label) {
    const auto byte = static_cast<unsigned char>(c);
    if (byte < 0x20 || byte == 0x7f) refuse("holds a control character");
  }
  std::string name = label;
  for (char& c : name)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '.' && c != '-' && c != '_' && c != '=') c = '_';
  for (const auto& taken : reserved)
    if (name == taken) refuse("is the name of a file written beside the cases' folders");
  return name;
}

std::string csv_field(const std::string& text) {
  if (text.find_first_of(",\"\r\n") == std::string::npos) return text;
  std::string quoted = "\"";
  for (const char c : text) quoted += c == '"' ? std::string("\"\"") : std::string(1, c);
  return quoted + "\"";
}

std::uint64_t fingerprint(std::string_view text, std::uint64_t hash) {
  for (const unsigned char c : text) {
    hash ^= c;
    hash *= kFnvPrime;
  }
  return hash;
}

std::uint64_t file_digest(const std::filesystem::path& path) {
  Descriptor file(::open(path.c_str(), O_RDONLY | O_CLOEXEC));
  if (file.get() < 0) throw Error("'" + path.string() + "': cannot read it (" + std::strerror(errno) + ")");
  std::vector<char> buffer(1 << 20);
  std::uint64_t hash = 14695981039346656037ull;
  std::uint64_t length = 0;
  for (bool end = false; !end;) {
    // Fills the buffer whole (a read may return less), so the words are the same however
    // the system splits the reads.
    std::size_t filled = 0;
    while (filled < buffer.size()) {
      const ssize_t count = ::read(file.get(), buffer.data() + filled, buffer.size() - filled);
      if (count < 0 && errno == EINTR) continue;
      if (count < 0) throw Error("'" + path.string() + "': cannot read it (" + std::strerror(errno) + ")");
      if (count == 0) {
        end = true;
        break;
      }
      filled += static_cast<std::size_t>(count);
    }
    const std::size_t words = filled / 8;
    for (std::size_t w = 0; w < words; ++w) {
      std::uint64_t word;
      std::memcpy(&word, buffer.data() + 8 * w, 8);
      hash = (hash ^ word) * kFnvPrime;
      hash ^= hash >> 32;  // folds the high bits down, which a plain multiply never feeds back
    }
    // Only the last buffer can end mid-word; its tail is hashed byte-wise.
    hash = fingerprint(std::string_view(buffer.data() + 8 * words, filled - 8 * words), hash);
    length += filled;
  }
  return (hash ^ length) * kFnvPrime;
}

std::string hex(std::uint64_t value) {
  char buffer[17];
  std::snprintf(buffer, sizeof buffer, "%016llx", static_cast<unsigned long long>(value));
  return buffer;
}

std::string not_found(const std::filesystem::path& path) {
  if (path.is_absolute()) return "file not found";
  std::error_code code;
  const std::filesystem::path base = std::filesystem::current_path(code);
  return "file not found (a relative path, taken from the working folder '" + (code ? std::string("?") : base.string()) + "')";
}

}  // namespace runout::core
