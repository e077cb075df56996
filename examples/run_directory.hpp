// A run directory claimed by one process at a time (simba_sac's --out), so that runs started
// together into one directory cannot overwrite each other: the second is refused, naming the
// process that holds the directory.
//
// The claim is OUT/.simba_run.lock, locked with flock(LOCK_EX | LOCK_NB) for the life of the
// RunDirectoryClaim and holding the owner's process id and start time. The kernel drops the lock
// when its process ends in any way (exit, crash, SIGKILL), so a claim left by a dead process is
// stale by construction: the next run takes it over (stale_owner() tells whose it was). POSIX
// only (flock), like the rest of simba_sac's file handling.
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <system_error>
#include <vector>

namespace simba_examples {

// The directory is held by another live process.
class RunDirectoryBusy : public std::runtime_error {
 public:
  RunDirectoryBusy(const std::string& message, std::string owner)
      : std::runtime_error(message), owner_(std::move(owner)) {}
  // The holder as its lock file describes it ("process 1234, started ..."), or "" if unreadable.
  const std::string& owner() const { return owner_; }

 private:
  std::string owner_;
};

class RunDirectoryClaim {
 public:
  static constexpr const char* kLockFile = ".simba_run.lock";

  // Creates `dir` (and its parents) if missing and claims it. Throws RunDirectoryBusy if another
  // live process holds it, std::runtime_error naming the directory and the system's reason if it
  // cannot be created or locked (a name too long, a loop of symbolic links, no permission).
  explicit RunDirectoryClaim(std::filesystem::path dir) : dir_(std::move(dir)) {
    namespace fs = std::filesystem;
    std::error_code ec;
    const fs::file_status before = fs::status(dir_, ec);
    if (ec && ec != std::errc::no_such_file_or_directory) fail("cannot use the directory", ec);
    if (!fs::exists(before)) {
      created_ = fs::create_directories(dir_, ec);
      if (ec) fail("cannot create the directory", ec);
    } else if (!fs::is_directory(before)) {
      fail("is not a directory", std::make_error_code(std::errc::not_a_directory));
    }
    const std::string lock = (dir_ / kLockFile).string();
    // A claim released (unlinked) between our open and our flock left us an orphaned inode: lock
    // again until the locked file is the one at the path.
    for (int attempt = 0;; ++attempt) {
      fd_ = ::open(lock.c_str(), O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW, 0644);
      if (fd_ < 0) fail_errno("cannot create the lock file " + lock);
      if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
        const int error = errno;
        const std::string owner = error == EWOULDBLOCK ? wait_for_owner() : std::string();
        ::close(fd_);
        fd_ = -1;
        if (error != EWOULDBLOCK) {
          errno = error;
          fail_errno("cannot lock " + lock);
        }
        undo_creation();
        throw RunDirectoryBusy(dir_.string() + " is in use by another run (" +
                                   (owner.empty() ? std::string("owner unknown") : owner) +
                                   "); wait for it to end, or give another --out",
                               owner);
      }
      struct stat held {
      }, at_path{};
      if (::fstat(fd_, &held) == 0 && ::stat(lock.c_str(), &at_path) == 0 &&
          held.st_ino == at_path.st_ino && held.st_dev == at_path.st_dev)
        break;
      ::close(fd_);
      fd_ = -1;
      if (attempt >= 100) fail_errno("cannot claim " + lock + " (it keeps changing)");
    }
    const std::string previous = read_owner();
    if (!previous.empty()) stale_owner_ = previous;
    write_owner();
  }

  // Releases the claim: removes the lock file (while still holding it, so that a process waiting
  // on the old file notices, see the constructor), then the lock; then the directory if this claim
  // created it and nothing was written into it.
  ~RunDirectoryClaim() { abandon(); }

  RunDirectoryClaim(const RunDirectoryClaim&) = delete;
  RunDirectoryClaim& operator=(const RunDirectoryClaim&) = delete;

  // Releases the claim now and removes the directory if this claim created it and it is empty (a
  // run refused before it wrote anything leaves no trace).
  void abandon() {
    if (fd_ < 0) return;
    ::unlink((dir_ / kLockFile).c_str());
    ::close(fd_);
    fd_ = -1;
    undo_creation();
  }

  const std::filesystem::path& directory() const { return dir_; }
  bool created_directory() const { return created_; }
  // The owner recorded in a lock file this claim took over from a process that ended without
  // releasing it (killed, crashed), if any.
  const std::optional<std::string>& stale_owner() const { return stale_owner_; }

 private:
  [[noreturn]] void fail(const std::string& what, const std::error_code& ec) const {
    throw std::runtime_error(dir_.string() + ": " + what + " (" + ec.message() + ")");
  }
  [[noreturn]] void fail_errno(const std::string& what) const {
    throw std::runtime_error(dir_.string() + ": " + what + " (" + std::strerror(errno) + ")");
  }

  void undo_creation() {
    if (!created_) return;
    std::error_code ec;
    std::filesystem::remove(dir_, ec);  // only if empty
    created_ = false;
  }

  // The holder's description. It writes it right after taking the lock, so a process refused in
  // between reads nothing yet, or the text of a dead earlier holder: wait up to half a second for
  // a description whose process is alive.
  std::string wait_for_owner() const {
    std::string owner;
    for (int attempt = 0; attempt < 50; ++attempt) {
      owner = read_owner();
      long pid = 0;
      if (std::sscanf(owner.c_str(), "process %ld", &pid) == 1 && pid > 0 &&
          (::kill(static_cast<pid_t>(pid), 0) == 0 || errno == EPERM))
        return owner;
      ::usleep(10'000);
    }
    return owner;
  }

  std::string read_owner() const {
    std::string text;
    char buf[256];
    if (::lseek(fd_, 0, SEEK_SET) != 0) return text;
    ssize_t n;
    while ((n = ::read(fd_, buf, sizeof buf)) > 0 && text.size() < 1024)
      text.append(buf, static_cast<std::size_t>(n));
    while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
    return text;
  }

  void write_owner() const {
    char when[64] = "?";
    const std::time_t now = std::time(nullptr);
    std::tm utc{};
    if (::gmtime_r(&now, &utc)) std::strftime(when, sizeof when, "%Y-%m-%d %H:%M:%S UTC", &utc);
    const std::string text =
        "process " + std::to_string(::getpid()) + ", started " + std::string(when) + "\n";
    if (::ftruncate(fd_, 0) != 0 || ::pwrite(fd_, text.data(), text.size(), 0) < 0) {
      // The claim holds without the description; only the busy message of another run is poorer.
    }
  }

  std::filesystem::path dir_;
  int fd_ = -1;
  bool created_ = false;
  std::optional<std::string> stale_owner_;
};

// Removes the temporaries that atomic writes (simba::write_file_atomically: NAME.tmp.<hex>) of the
// files in `names` left in `dir` when their process was killed mid-write. Call it only while
// holding the directory's claim, when no write of this run is under way. Returns how many.
inline int remove_stale_temporaries(const std::filesystem::path& dir,
                                    const std::vector<std::string>& names) {
  namespace fs = std::filesystem;
  int removed = 0;
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string file = it->path().filename().string();
    for (const std::string& name : names) {
      const std::string prefix = name + ".tmp.";
      if (file.size() > prefix.size() && file.compare(0, prefix.size(), prefix) == 0) {
        std::error_code rm;
        if (fs::remove(it->path(), rm)) ++removed;
        break;
      }
    }
  }
  return removed;
}

}  // namespace simba_examples
