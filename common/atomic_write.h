// Writing output files atomically: to a temporary file in the destination folder, then rename.
#pragma once

#include <functional>
#include <string>

namespace xparam {

/// Writes `content` to `path` atomically. Throws std::runtime_error if the folder is not
/// writable. A crash or exception leaves no file at `path` (and removes the temporary).
void write_file_atomic(const std::string& path, const std::string& content);

/// Calls `writer(tmp_path)` to produce the file, then renames it to `path`. If the writer
/// throws or returns false, the temporary is removed and nothing appears at `path`.
void write_with_atomic_rename(const std::string& path,
                              const std::function<bool(const std::string&)>& writer);

/// Reads a whole file. Throws InvalidInputError(path, ...) if missing or unreadable.
std::string read_file(const std::string& path);

}  // namespace xparam
