#pragma once
/// \file
/// Checked file writes and content digests. Every write of the project ends in
/// write_file(), so a full disk or a file-size limit is one error naming the file and the
/// system's reason (ENOSPC, EFBIG), never a crash or a silently short file; the digests let
/// a pipeline tell whether a folder still holds what a stage wrote.

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

namespace runout::core {

/// Writes `bytes` to `path` (created or truncated), checking every write and the close.
/// On failure the file is removed.
/// \param[in] what how the message names the file, e.g. "VTK file" (default "output").
/// \throws Error "WHAT 'PATH': cannot write it (REASON)".
void write_file(const std::filesystem::path& path, std::string_view bytes, const std::string& what = "output");

/// Replaces `path` with `bytes` whole or not at all: written to `path`.partial, then renamed,
/// so a reader (another rank, a resumed run) sees the old file or the new one, never a part.
/// \throws Error as write_file does, or if the rename fails (the partial file is removed).
void write_file_whole(const std::filesystem::path& path, std::string_view bytes, const std::string& what = "output");

/// "file not found" for `path`, naming the base a relative path was taken from (every path in a
/// configuration file, a pipeline or on the command line is relative to the working folder).
std::string not_found(const std::filesystem::path& path);

/// FNV-1a, 64 bits, of `text`: a stable fingerprint (std::hash is not promised to be stable).
std::uint64_t fingerprint(std::string_view text, std::uint64_t hash = 14695981039346656037ull);

/// Digest of a file's content: an FNV-style hash over its 8-byte words and its length,
/// ~8x faster than byte-wise FNV-1a (it reads a gigabyte of snapshots in about a second).
/// It detects change, not tampering.
/// \throws Error naming the file if it cannot be read.
std::uint64_t file_digest(const std::filesystem::path& path);

/// `value` as 16 lower-case hexadecimal digits.
std::string hex(std::uint64_t value);

}  // namespace runout::core
