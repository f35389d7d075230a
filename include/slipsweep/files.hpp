#pragma once
/// @file files.hpp
/// How slipsweep touches the files it writes (docs/safety.md):
/// - every command that writes OUT first takes an exclusive lock on OUT's name (OutputLock,
///   an flock on "OUT.lock" held for the whole command), before it looks at, removes or
///   truncates anything; a second command on the same OUT refuses and changes nothing;
/// - every file it creates is created new (O_CREAT | O_EXCL | O_NOFOLLOW, or HDF5's
///   H5F_ACC_EXCL, which the sec2 driver maps to O_CREAT | O_EXCL): it never opens a file through
///   a link it did not make; a stale entry at one of its own temporary names (a link, or the
///   leftover of a killed command) is removed as an entry, never written through;
/// - results appear by rename(2), which replaces a link at OUT by the file;
/// - an output that is the same file as one of the command's inputs is refused.

#include <string>
#include <vector>

namespace slipsweep {

/// An exclusive advisory lock on the name of an output file: flock(2) on "<out>.lock" (created
/// new with O_EXCL | O_NOFOLLOW, holding the owner's pid), held until destroyed; the lock file is
/// removed then, while still locked. A stale lock file (its command was killed: nobody holds the
/// lock) is replaced. Works between processes and between two locks of one process.
class OutputLock {
 public:
  /// Lock `out`. InputError "another slipsweep is writing OUT (pid N)" when another command holds
  /// it; InputError when "<out>.lock" is a link or a file that is not a slipsweep lock file.
  static OutputLock acquire(const std::string& out);
  OutputLock() = default;
  OutputLock(OutputLock&& o) noexcept;
  OutputLock& operator=(OutputLock&& o) noexcept;
  OutputLock(const OutputLock&) = delete;
  OutputLock& operator=(const OutputLock&) = delete;
  ~OutputLock();
  bool held() const { return fd_ >= 0; }
  const std::string& path() const { return path_; }  ///< the lock file, "<out>.lock"
  /// Unlock now (removes the lock file first).
  void release() noexcept;

 private:
  int fd_ = -1;
  std::string path_;
};

/// The output of a small one-shot file (a series file, the boundaries: HDF5 or CSV by
/// its extension), claimed before the work that fills it: the lock on its name
/// (files.hpp) is taken and held until destroyed, the extension checked (.h5/.hdf5 or .csv) and
/// an existing file refused unless `force` (InputError for each).
struct SeriesOutput {
  SeriesOutput(const std::string& path, bool force);
  std::string path;
  bool force = false;
  bool hdf5 = false;  ///< by the extension: HDF5, else CSV
  OutputLock lock;
};

/// The lock file of output `out`.
std::string lock_path(const std::string& out);

/// Whether anything (a file, a directory, a link, even a dangling one) is at `path` (lstat).
bool entry_exists(const std::string& path);
/// InputError when `path` is a symbolic link or exists and is not a regular file (`role` says
/// what the file is for: "the interrupted run", "the shard", ...).
void require_regular_or_absent(const std::string& path, const std::string& role);
/// Remove whatever entry is at `path`, one of a command's own temporary names, without following
/// it (a link is removed as a link). The caller holds the output's lock, so the entry belongs to
/// no running command. InputError for a directory.
void remove_stale(const std::string& path);
/// Create `path` new, for writing (O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, mode
/// 0644 less the umask); RuntimeError naming it otherwise. Returns the descriptor.
int create_new(const std::string& path);
/// The names a command makes beside its output `out`, in the order they are checked: `out`
/// itself, then "<out>.partial" (the file being written), "<out>.tmp" (the canonical copy before
/// it is published) and "<out>.lock" (lock_path).
inline constexpr const char* kOutputSuffixes[] = {"", ".partial", ".tmp", ".lock"};
/// InputError when `out`, or one of the names made beside it (kOutputSuffixes), is the same
/// file as one of `inputs` (same device and inode, so "./s.json", "dir/../s.json" and hard
/// links are caught); absent names are never inputs. `option` names the output in the
/// message ("-o").
void refuse_output_is_input(const std::string& out, const std::vector<std::string>& inputs,
                            const std::string& option = "-o");

}  // namespace slipsweep
