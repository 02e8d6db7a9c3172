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

// "cannot write PATH: REASON", one line (a library's message may hold newlines).
[[noreturn]] void WriteFailed(const std::string& path, std::string reason) {
  for (char& c : reason)
    if (c == '\n' || c == '\r') c = ' ';
  throw std::runtime_error("cannot write " + path + ": " + reason);
}

// Flushes `tmp` to the disk: a full disk or a failing device shows here at the latest.
int SyncFile(const std::string& tmp) {
  const int fd = ::open(tmp.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return errno;
  int err = ::fsync(fd) == 0 ? 0 : errno;
  if (::close(fd) != 0 && !err) err = errno;
  return err;
}

// Renames `tmp` onto `path`, or removes it and fails naming `path`.
void Commit(const std::string& tmp, const std::string& path) {
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    WriteFailed(path, std::strerror(err));
  }
}
}  // namespace

void WriteFileAtomicVia(const std::string& path, const std::function<void(const std::string& tmp)>& write) {
  const std::string tmp = TempPathFor(path);
  try {
    write(tmp);
  } catch (const InputError&) {
    ::unlink(tmp.c_str());
    throw;
  } catch (const std::exception& e) {
    ::unlink(tmp.c_str());
    WriteFailed(path, e.what());
  } catch (...) {
    ::unlink(tmp.c_str());
    throw;
  }
  if (const int err = SyncFile(tmp)) {
    ::unlink(tmp.c_str());
    WriteFailed(path, std::strerror(err));
  }
  Commit(tmp, path);
}

void WriteFileAtomic(const std::string& path, const std::string& bytes) {
  const std::string tmp = TempPathFor(path);
  // POSIX calls, so that every failure has its errno: a read-only folder fails the open
  // (EROFS, EACCES), a full disk the write, fsync or close (ENOSPC, EDQUOT).
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
  if (fd < 0) WriteFailed(path, std::strerror(errno));
  int err = 0;
  for (size_t done = 0; done < bytes.size() && !err;) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n >= 0) done += static_cast<size_t>(n);
    else if (errno != EINTR) err = errno;
  }
  if (!err && ::fsync(fd) != 0) err = errno;
  if (::close(fd) != 0 && !err) err = errno;
  if (err) {
    ::unlink(tmp.c_str());
    WriteFailed(path, std::strerror(err));
  }
  Commit(tmp, path);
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

void CheckWritableDir(const std::string& dir) {
  MakeDirs(dir);
  const std::string probe = (fs::path(dir) / (".probe.tmp" + std::to_string(::getpid()))).string();
  const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
  if (fd < 0) throw std::runtime_error("cannot write to " + dir + ": " + std::strerror(errno));
  ::close(fd);
  ::unlink(probe.c_str());
}

}  // namespace stepover
