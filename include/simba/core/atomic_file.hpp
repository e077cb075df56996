// Replaces a file's content atomically: readers see the old bytes or the new ones, never a mix.
//
//   simba::write_file_atomically("runs/x/summary.json", text);
//
// The bytes go to a new temporary file next to `path` (created with O_CREAT|O_EXCL|O_NOFOLLOW under
// a unique name, so nothing already at that name, a symbolic link included, is ever opened or
// written through), which is fsynced and renamed over `path`; then the directory is fsynced. A
// link at `path` itself is replaced by the file, its target is left alone. On failure the
// temporary is removed, `path` is unchanged and std::runtime_error names the file and the reason.
#pragma once

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <stdexcept>
#include <string>

namespace simba {

namespace detail {

inline std::string atomic_file_error(const std::string& path, const std::string& what, int error) {
  return "write_file_atomically: " + what + " for '" + path + "': " + std::strerror(error);
}

}  // namespace detail

inline void write_file_atomically(const std::string& path, const std::string& bytes) {
  // pid, a per-process counter and the clock make the name unique among concurrent writers; O_EXCL
  // makes a collision an EEXIST (retried under the next name), never an open of someone's file.
  static std::atomic<std::uint64_t> counter{0};
  std::string tmp;
  int fd = -1;
  for (int attempt = 0; attempt < 100 && fd < 0; ++attempt) {
    char suffix[64];
    std::snprintf(suffix, sizeof suffix, ".tmp.%ld.%llu.%llx", static_cast<long>(::getpid()),
                  static_cast<unsigned long long>(counter.fetch_add(1)),
                  static_cast<unsigned long long>(::time(nullptr)));
    tmp = path + suffix;
    fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644);
    if (fd < 0 && errno != EEXIST)
      throw std::runtime_error(
          detail::atomic_file_error(path, "cannot create '" + tmp + "'", errno));
  }
  if (fd < 0)
    throw std::runtime_error(detail::atomic_file_error(path, "no free temporary name", EEXIST));

  const auto abandon = [&](const std::string& what, int error) {
    if (fd >= 0) ::close(fd);
    ::unlink(tmp.c_str());
    throw std::runtime_error(detail::atomic_file_error(path, what + " '" + tmp + "'", error));
  };
  const char* data = bytes.data();
  std::size_t left = bytes.size();
  while (left > 0) {
    const ssize_t n = ::write(fd, data, left);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) abandon("cannot write", n == 0 ? EIO : errno);
    data += n;
    left -= static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0) abandon("cannot fsync", errno);
  const int closed = ::close(fd);
  fd = -1;
  if (closed != 0) abandon("cannot close", errno);
  if (::rename(tmp.c_str(), path.c_str()) != 0) abandon("cannot rename", errno);

  // Makes the rename durable; best effort, the file itself is complete.
  const auto slash = path.find_last_of('/');
  const std::string dir = slash == std::string::npos ? "."
                          : slash == 0               ? "/"
                                                     : path.substr(0, slash);
  const int dir_fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dir_fd >= 0) {
    ::fsync(dir_fd);
    ::close(dir_fd);
  }
}

}  // namespace simba
