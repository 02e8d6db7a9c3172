#include "core/atomic_file.h"

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include <fcntl.h>
#include <unistd.h>

#include "core/error.h"

namespace stepover {
namespace fs = std::filesystem;

namespace {
std::string TempPathFor(const std::string& path) {
  static std::atomic<unsigned> counter{0};
  fs::path p(path);
  std::string stem = p.stem().string();
  std::string ext = p.extension().string();
  std::string name = "." + stem + ".tmp" + std::to_string(::getpid()) + "_" +
                     std::to_string(counter.fetch_add(1)) + ext;
  return (p.parent_path() / name).string();
}

void FsyncPath(const std::string& path) {
  int fd = ::open(path.c_str(), O_RDONLY);
  if (fd >= 0) {
    ::fsync(fd);
    ::close(fd);
  }
}
}  // namespace

void WriteFileAtomicVia(const std::string& path, const std::function<void(const std::string& tmp)>& write) {
  const std::string tmp = TempPathFor(path);
  try {
    write(tmp);
  } catch (...) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw;
  }
  FsyncPath(tmp);
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw std::runtime_error("cannot write " + path + ": " + ec.message());
  }
}

void WriteFileAtomic(const std::string& path, const std::string& bytes) {
  WriteFileAtomicVia(path, [&](const std::string& tmp) {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error("cannot open " + tmp + " for writing: " + std::strerror(errno));
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    out.flush();
    if (!out) throw std::runtime_error("cannot write " + tmp);
  });
}

void WriteFileAtomic(const std::string& path, const std::vector<unsigned char>& bytes) {
  WriteFileAtomic(path, std::string(bytes.begin(), bytes.end()));
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, "", "a readable file");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void MakeDirs(const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec && !fs::is_directory(dir)) throw std::runtime_error("cannot create directory " + dir + ": " + ec.message());
}

}  // namespace stepover
