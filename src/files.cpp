/// @file files.cpp
/// files.hpp: the output lock, exclusive creation, stale temporaries and output = input checks.
#include "slipsweep/files.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <utility>

#include "slipsweep/model.hpp"
#include "slipsweep/output.hpp"

namespace slipsweep {
namespace {

/// What a lock file holds: "slipsweep pid N\n".
constexpr const char* kLockPrefix = "slipsweep pid ";
/// A lock file is at most this long; anything longer is not ours.
constexpr std::size_t kLockMaxBytes = 64;
/// Attempts to take the lock while other commands create and remove lock files at the same
/// name (each attempt ends in a lock, a refusal, or a lost race with one of them).
constexpr int kLockAttempts = 100;

std::string sys_error(const std::string& path, const std::string& what) {
  return path + ": " + what + ": " + std::strerror(errno);
}

/// The content of a lock file, read from `fd` (at most kLockMaxBytes + 1 bytes).
std::string read_small(int fd) {
  char buf[kLockMaxBytes + 1];
  std::size_t n = 0;
  while (n < sizeof buf) {
    const ssize_t r = ::pread(fd, buf + n, sizeof buf - n, static_cast<off_t>(n));
    if (r <= 0) break;
    n += static_cast<std::size_t>(r);
  }
  return std::string(buf, n);
}

/// A lock file of ours: empty (its command died before writing the pid) or "slipsweep pid N\n".
bool is_lock_content(const std::string& s) {
  if (s.empty()) return true;
  if (s.size() > kLockMaxBytes || s.rfind(kLockPrefix, 0) != 0) return false;
  for (std::size_t i = std::strlen(kLockPrefix); i < s.size(); ++i)
    if (!(s[i] >= '0' && s[i] <= '9') && !(s[i] == '\n' && i + 1 == s.size())) return false;
  return true;
}

std::string pid_of(const std::string& content) {
  if (content.rfind(kLockPrefix, 0) != 0) return "unknown";
  std::string pid = content.substr(std::strlen(kLockPrefix));
  while (!pid.empty() && pid.back() == '\n') pid.pop_back();
  return pid.empty() ? "unknown" : pid;
}

}  // namespace

std::string lock_path(const std::string& out) { return out + ".lock"; }

OutputLock OutputLock::acquire(const std::string& out) {
  const std::string path = lock_path(out);
  for (int attempt = 0; attempt < kLockAttempts; ++attempt) {
    // 1. Open the lock file: new (ours, we write the pid), or an existing one read-only (we
    //    never write through an entry we did not make).
    bool created = true;
    int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644);
    if (fd < 0 && errno == EEXIST) {
      created = false;
      fd = ::open(path.c_str(), O_RDONLY | O_NOFOLLOW | O_CLOEXEC | O_NONBLOCK);
      if (fd < 0 && errno == ENOENT) continue;  // removed meanwhile
      if (fd < 0 && errno == ELOOP)
        throw InputError(path + ": is a symbolic link; slipsweep never writes through a link it did not make: "
                                "remove it");
    }
    if (fd < 0) throw RuntimeError(sys_error(path, "cannot create the lock file"));
    // 2. Lock it, or report who has it.
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      const int err = errno;
      const std::string content = read_small(fd);
      ::close(fd);
      if (err == EWOULDBLOCK)
        throw InputError("another slipsweep is writing " + out + " (pid " + pid_of(content) + "); " + path +
                         " is its lock");
      errno = err;
      throw RuntimeError(sys_error(path, "cannot lock"));
    }
    // 3. Still the file at that name? (Its holder may have removed it before unlocking.)
    struct stat held {}, named {};
    if (::fstat(fd, &held) != 0 || ::lstat(path.c_str(), &named) != 0 || held.st_dev != named.st_dev ||
        held.st_ino != named.st_ino) {
      ::close(fd);
      continue;
    }
    if (!created) {
      // Nobody holds it: the lock file of a command that was killed. Replace it, unless it is
      // not one of ours (then it is the user's, and stays).
      if (!S_ISREG(held.st_mode) || held.st_nlink != 1 || !is_lock_content(read_small(fd))) {
        ::close(fd);
        throw InputError(path + ": exists and is not a slipsweep lock file; move it away");
      }
      ::unlink(path.c_str());
      ::close(fd);
      continue;
    }
    const std::string content = kLockPrefix + std::to_string(::getpid()) + "\n";
    if (::write(fd, content.data(), content.size()) != static_cast<ssize_t>(content.size())) {
      const int err = errno;
      ::unlink(path.c_str());
      ::close(fd);
      errno = err;
      throw RuntimeError(sys_error(path, "cannot write the lock file"));
    }
    OutputLock lock;
    lock.fd_ = fd;
    lock.path_ = path;
    return lock;
  }
  throw RuntimeError(path + ": could not take the lock (other commands keep creating and removing it)");
}

OutputLock::OutputLock(OutputLock&& o) noexcept : fd_(std::exchange(o.fd_, -1)), path_(std::move(o.path_)) {}
OutputLock& OutputLock::operator=(OutputLock&& o) noexcept {
  if (this != &o) {
    release();
    fd_ = std::exchange(o.fd_, -1);
    path_ = std::move(o.path_);
  }
  return *this;
}
OutputLock::~OutputLock() { release(); }

void OutputLock::release() noexcept {
  if (fd_ < 0) return;
  // Removed while locked: a command that opened this file meanwhile finds, once it has the
  // lock, that the name no longer leads to it, and tries again.
  struct stat held {}, named {};
  if (::fstat(fd_, &held) == 0 && ::lstat(path_.c_str(), &named) == 0 && held.st_dev == named.st_dev &&
      held.st_ino == named.st_ino)
    ::unlink(path_.c_str());
  ::close(fd_);
  fd_ = -1;
}

SeriesOutput::SeriesOutput(const std::string& path_, bool force_) : path(path_), force(force_) {
  hdf5 = path.ends_with(".h5") || path.ends_with(".hdf5");
  if (!hdf5 && !path.ends_with(".csv"))
    throw InputError("-o " + path + ": unknown extension (use .h5, .hdf5 or .csv)");
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  std::error_code ec;
  if (!parent.empty()) std::filesystem::create_directories(parent, ec);
  lock = OutputLock::acquire(path);
  if (!force && entry_exists(path)) throw InputError(path + ": exists; use --force to overwrite");
}

bool entry_exists(const std::string& path) {
  struct stat st {};
  return ::lstat(path.c_str(), &st) == 0;
}

void require_regular_or_absent(const std::string& path, const std::string& role) {
  struct stat st {};
  if (::lstat(path.c_str(), &st) != 0) return;
  if (S_ISLNK(st.st_mode))
    throw InputError(path + " (" + role + ") is a symbolic link; slipsweep never writes through a link it did not "
                            "make: remove it");
  if (!S_ISREG(st.st_mode)) throw InputError(path + " (" + role + ") is not a regular file");
}

void remove_stale(const std::string& path) {
  struct stat st {};
  if (::lstat(path.c_str(), &st) != 0) return;
  if (S_ISDIR(st.st_mode)) throw InputError(path + ": is a directory; slipsweep needs this name for a file");
  if (::unlink(path.c_str()) != 0 && errno != ENOENT) throw RuntimeError(sys_error(path, "cannot remove"));
}

int create_new(const std::string& path) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644);
  if (fd < 0) throw RuntimeError(sys_error(path, "cannot create the file"));
  return fd;
}

void refuse_output_is_input(const std::string& out, const std::vector<std::string>& inputs,
                            const std::string& option) {
  for (const std::string suffix : kOutputSuffixes) {
    const std::string name = out + suffix;
    struct stat o {};
    if (::stat(name.c_str(), &o) != 0) continue;
    for (const std::string& in : inputs) {
      struct stat i {};
      if (::stat(in.c_str(), &i) != 0 || i.st_dev != o.st_dev || i.st_ino != o.st_ino) continue;
      const std::string which = suffix.empty() ? "" : " (its " + suffix + " file " + name + ")";
      throw InputError(option + " " + out + which + ": is the input file " + in + "; choose another output");
    }
  }
}

}  // namespace slipsweep
