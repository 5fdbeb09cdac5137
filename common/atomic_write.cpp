#include "common/atomic_write.h"

#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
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
}  // namespace

void write_with_atomic_rename(const std::string& path,
                              const std::function<bool(const std::string&)>& writer) {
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
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InvalidInputError(path, "cannot open file for reading");
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

}  // namespace xparam
