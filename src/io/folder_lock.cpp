#include "dem/io/folder_lock.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <thread>

#include "dem/core/error.hpp"

namespace dem {

namespace {

/// The folders this process holds, by absolute path: the open directory whose flock is the lock.
std::map<std::string, int>& held() {
  static std::map<std::string, int> h;
  return h;
}

std::string key_of(const std::string& dir) {
  std::error_code ec;
  const auto p = std::filesystem::absolute(dir, ec);
  return (ec ? std::filesystem::path(dir) : p).lexically_normal().string();
}

}  // namespace

void hold_folder_lock(const Comm& comm, const std::string& dir, double wait_s, bool quiet) {
  std::string err;
  if (comm.is_master() && !held().count(key_of(dir)) && std::filesystem::is_directory(dir)) {
    const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd >= 0) {
      bool said = false;
      const auto t0 = std::chrono::steady_clock::now();
      while (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
        if (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() > wait_s) {
          err = "output folder '" + dir + "' is being written by another dem_triaxial process (it holds the folder's "
                "lock); nothing was done here";
          break;
        }
        if (!said && !quiet) {
          std::fprintf(stderr, "[dem] output folder %s is held by another dem_triaxial process: waiting up to %.0f s\n",
                       dir.c_str(), wait_s);
          std::fflush(stderr);
          said = true;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
      }
      if (err.empty()) held()[key_of(dir)] = fd;
      else ::close(fd);
    }
  }
  comm.bcast_string(err);
  if (!err.empty()) throw BusyError(err);
}

void release_folder_lock(const std::string& dir) {
  const auto it = held().find(key_of(dir));
  if (it == held().end()) return;
  ::close(it->second);
  held().erase(it);
}

}  // namespace dem
