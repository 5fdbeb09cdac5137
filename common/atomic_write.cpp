#include "common/atomic_write.h"

#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>

#include "common/errors.h"

namespace xparam {
namespace {
std::string temp_name(const std::string& path) {
  namespace fs = std::filesystem;
  fs::path p(path);
  std::string name = "." + p.filename().string() + ".tmp." + std::to_string(::getpid());
  return (p.parent_path() / name).string();
}

// Removes the temporaries of `path` (".<name>.tmp.<pid>") left by writers that no longer run:
// a process killed between creating its temporary and the rename (SIGKILL, or a signal the
// stage does not handle) cannot remove it, and nothing else would. A temporary whose pid is
// alive (another writer of the same file, or an unrelated process that got the pid) is kept.
void remove_stale_temporaries(const std::string& path) {
  namespace fs = std::filesystem;
  fs::path p(path);
  fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
  const std::string prefix = "." + p.filename().string() + ".tmp.";
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.size() <= prefix.size() || name.compare(0, prefix.size(), prefix) != 0) continue;
    const std::string digits = name.substr(prefix.size());
    if (digits.size() > 9 || digits.find_first_not_of("0123456789") != std::string::npos) continue;
    const long pid = std::stol(digits);
    if (pid <= 0 || pid == static_cast<long>(::getpid())) continue;
    if (::kill(static_cast<pid_t>(pid), 0) == 0 || errno != ESRCH) continue;
    std::error_code rm_ec;
    fs::remove(it->path(), rm_ec);
  }
}
}  // namespace

void write_with_atomic_rename(const std::string& path,
                              const std::function<bool(const std::string&)>& writer) {
  remove_stale_temporaries(path);
  std::string tmp = temp_name(path);
  bool ok = false;
  try {
    ok = writer(tmp);
  } catch (...) {
    std::remove(tmp.c_str());
    throw;
  }
  if (!ok) {
    std::remove(tmp.c_str());
    throw std::runtime_error(path + ": could not write output file");
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    throw std::runtime_error(path + ": could not move the temporary output into place");
  }
}

void write_file_atomic(const std::string& path, const std::string& content) {
  write_with_atomic_rename(path, [&](const std::string& tmp) {
    std::ofstream out(tmp, std::ios::binary);
    if (!out) return false;
    out.write(content.data(), static_cast<std::streamsize>(content.size()));
    out.close();
    return static_cast<bool>(out);
  });
}

std::string read_file(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw InvalidInputError(path, "file does not exist");
  if (std::filesystem::is_directory(path, ec)) throw InvalidInputError(path, "is a directory");
  std::FILE* in = std::fopen(path.c_str(), "rb");
  if (!in) throw InvalidInputError(path, "cannot open file for reading");
  // One read into a string of the file's size, then whatever is left if the size was unknown or
  // grew (a stream copy through rdbuf() took 13 % of xparam-smooth's samples on the horse, more
  // than half of what parsing its 5.4 MB partmap took).
  std::string text;
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  if (!ec && size > 0) {
    text.resize(static_cast<size_t>(size));
    text.resize(std::fread(&text[0], 1, text.size(), in));
  }
  char buffer[1 << 16];
  for (size_t got; (got = std::fread(buffer, 1, sizeof buffer, in)) > 0;) text.append(buffer, got);
  const bool failed = std::ferror(in) != 0;
  std::fclose(in);
  if (failed) throw InvalidInputError(path, "read error");
  return text;
}

}  // namespace xparam
