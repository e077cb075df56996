// Replacing a file atomically: readers of `path` see either its previous content or the new one,
// never a mix, and a crash leaves at worst a stray temporary file next to it.
//
// POSIX (the default where <unistd.h> exists): the bytes go to a temporary file in the same
// directory, created exclusively under a fresh name (O_CREAT | O_EXCL | O_NOFOLLOW, mode 0644
// before the umask), so an existing file or symbolic link of that name is never opened, followed
// or overwritten; the temporary is written, fsynced, renamed over `path` and the directory is
// fsynced. rename() replaces a link at `path` itself, never the file it points to.
//
// Portable fallback (when SIMBA_NO_POSIX is defined, or no POSIX headers): std::ofstream to a
// fresh temporary name that does not exist yet (checked with std::filesystem, which cannot make
// the check and the creation one step), flushed, then std::rename; on systems whose rename does
// not replace an existing file the old file is removed first, which is not atomic. No fsync.
#pragma once

#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <stdexcept>
#include <string>

#if !defined(SIMBA_NO_POSIX) && (defined(__unix__) || defined(__APPLE__))
#define SIMBA_POSIX_IO 1
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#else
#define SIMBA_POSIX_IO 0
#include <filesystem>
#include <fstream>
#include <system_error>
#endif

namespace simba {

namespace detail {

// A name for a temporary next to `path`: path + ".tmp." + a value unique within this process
// (a counter) mixed with the process id (POSIX) and the clock, so that concurrent writers, even
// in several processes, pick different names. Creation is exclusive anyway; this only makes a
// collision (and a retry) unlikely.
inline std::string temporary_name_for(const std::string& path) {
  static std::atomic<std::uint64_t> counter{0};
  std::uint64_t z = counter.fetch_add(1) * 0x9E3779B97F4A7C15ULL;
  z ^= static_cast<std::uint64_t>(std::chrono::steady_clock::now().time_since_epoch().count());
#if SIMBA_POSIX_IO
  z ^= static_cast<std::uint64_t>(::getpid()) << 32;
#endif
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  z ^= z >> 31;
  char suffix[24];
  std::snprintf(suffix, sizeof suffix, ".tmp.%016llx", static_cast<unsigned long long>(z));
  return path + suffix;
}

inline constexpr int kTemporaryNameAttempts = 100;

#if SIMBA_POSIX_IO

[[noreturn]] inline void atomic_write_fail(const std::string& path, const std::string& what,
                                           int error) {
  throw std::runtime_error("write_file_atomically '" + path + "': " + what + ": " +
                           std::strerror(error));
}

inline bool write_all_fd(int fd, const unsigned char* data, std::size_t size) {
  while (size > 0) {
    const ssize_t n = ::write(fd, data, size);
    if (n < 0 && errno == EINTR) continue;
    if (n == 0) errno = EIO;  // no progress and no error code: report it as an I/O error
    if (n <= 0) return false;
    data += n;
    size -= static_cast<std::size_t>(n);
  }
  return true;
}

// Makes the rename durable. Best effort: the file itself is already complete and synced.
inline void sync_directory_of(const std::string& path) {
  const auto slash = path.find_last_of('/');
  const std::string dir = slash == std::string::npos ? "."
                          : slash == 0               ? "/"
                                                     : path.substr(0, slash);
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return;
  ::fsync(fd);
  ::close(fd);
}

#endif

}  // namespace detail

// Replaces `path` by `size` bytes at `data` as described above. Throws std::runtime_error naming
// `path`, the step that failed and the system's reason; `path` is then untouched and no temporary
// file is left behind.
inline void write_file_atomically(const std::string& path, const void* data, std::size_t size) {
  const auto* bytes = static_cast<const unsigned char*>(data);
#if SIMBA_POSIX_IO
  std::string tmp;
  int fd = -1;
  for (int attempt = 0; fd < 0; ++attempt) {
    tmp = detail::temporary_name_for(path);
    fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644);
    if (fd < 0 && (errno != EEXIST || attempt + 1 == detail::kTemporaryNameAttempts))
      detail::atomic_write_fail(path, "cannot create the temporary file '" + tmp + "'", errno);
  }
  const auto abandon = [&](const std::string& what) {
    const int error = errno;
    if (fd >= 0) ::close(fd);
    ::unlink(tmp.c_str());
    detail::atomic_write_fail(path, what + " '" + tmp + "'", error);
  };
  if (!detail::write_all_fd(fd, bytes, size)) abandon("cannot write");
  if (::fsync(fd) != 0) abandon("cannot fsync");
  const int closed = ::close(fd);
  fd = -1;
  if (closed != 0) abandon("cannot close");
  if (::rename(tmp.c_str(), path.c_str()) != 0) abandon("cannot rename");
  detail::sync_directory_of(path);
#else
  namespace fs = std::filesystem;
  std::string tmp;
  for (int attempt = 0;; ++attempt) {
    tmp = detail::temporary_name_for(path);
    std::error_code ec;
    if (!fs::exists(fs::symlink_status(tmp, ec))) break;
    if (attempt + 1 == detail::kTemporaryNameAttempts)
      throw std::runtime_error("write_file_atomically '" + path + "': no free temporary file name");
  }
  const auto abandon = [&](const std::string& what) {
    std::remove(tmp.c_str());
    throw std::runtime_error("write_file_atomically '" + path + "': " + what + " '" + tmp + "'");
  };
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) abandon("cannot create the temporary file");
    out.write(reinterpret_cast<const char*>(bytes), static_cast<std::streamsize>(size));
    out.flush();
    if (!out) abandon("cannot write");
    out.close();
    if (!out) abandon("cannot close");
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    // Some systems' rename does not replace an existing file.
    std::error_code ec;
    if (!fs::is_regular_file(fs::symlink_status(path, ec)) || std::remove(path.c_str()) != 0 ||
        std::rename(tmp.c_str(), path.c_str()) != 0)
      abandon("cannot rename");
  }
#endif
}

inline void write_file_atomically(const std::string& path, const std::string& bytes) {
  write_file_atomically(path, bytes.data(), bytes.size());
}

}  // namespace simba
