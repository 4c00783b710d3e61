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
#include <vector>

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

/// The folder name a label (a sweep's case, an ensemble's member) is given: the label with
/// characters other than letters, digits and `. - _ =` made `_` (a path separator too: "K_s /
/// 100" is a label's text, and its folder stays inside the sweep's). The one way a label becomes
/// a folder, so none can leave its parent or collide with what runout writes beside it.
/// \throws ConfigError "WHERE: the label 'LABEL' ..." for an empty label, `.`, `..`, one that
/// starts with a dot (`../x`; names starting with one are runout's bookkeeping), one holding a
/// control character, or one whose folder name is one of `reserved` (the files written beside
/// the case folders).
std::string folder_name_for_label(const std::string& label, const std::string& where, const std::vector<std::string>& reserved);

/// `text` as one CSV field (RFC 4180): quoted, with quotes doubled, where it holds a comma, a
/// quote or a line break.
std::string csv_field(const std::string& text);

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
