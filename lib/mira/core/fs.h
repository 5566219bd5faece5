// Files: atomic writes (temporary name, flush, fsync, rename), reads with clear errors.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

namespace mira::core {

// Writes `content` to `path` so that a reader (or a process killed mid-way) sees either the old
// file or the whole new one, never a part: temporary file in the same folder, fsync, rename,
// fsync of the folder. Throws RuntimeError naming the file and the reason (e.g. disk full).
void WriteFileAtomic(const std::filesystem::path& path, std::string_view content);

// The whole file; throws RuntimeError naming the file when it cannot be read.
std::string ReadFile(const std::filesystem::path& path);

// Creates `path` and its parents; throws RuntimeError naming the folder.
void CreateDirectories(const std::filesystem::path& path);

// Points the symbolic link `link` at `target` atomically (a new link renamed over the old one).
void ReplaceSymlink(const std::filesystem::path& target, const std::filesystem::path& link);

// strerror-based text for errno `err`, e.g. "No space left on device".
std::string ErrnoText(int err);

}  // namespace mira::core
