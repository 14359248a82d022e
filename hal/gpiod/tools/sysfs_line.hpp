// SysfsAttr: one gpio-sim sysfs attribute (/sys/devices/platform/gpio-sim.N/gpiochipM/
// sim_gpioK/{pull,value}), opened once and then read or written with one pread/pwrite
// at offset 0 per call, so the helpers' loops make one system call per access and no
// allocation. Host tool code.
#pragma once

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string>

namespace bodyschema::hal::gpiod::sim {

class SysfsAttr {
 public:
  SysfsAttr() = default;
  SysfsAttr(const SysfsAttr&) = delete;
  SysfsAttr& operator=(const SysfsAttr&) = delete;
  ~SysfsAttr() {
    if (fd_ >= 0) ::close(fd_);
  }

  /// dir/sim_gpio<line>/<attr>; false with error() naming the file and the cause.
  bool open(const std::string& dir, unsigned line, const char* attr, bool write) {
    path_ = dir + "/sim_gpio" + std::to_string(line) + "/" + attr;
    fd_ = ::open(path_.c_str(), write ? O_WRONLY : O_RDONLY);
    if (fd_ < 0) {
      error_ = path_ + ": " + std::strerror(errno) +
               (errno == ENOENT ? " (is the gpio-sim chip there, with that many lines? see tools/uml/gpio-sim-setup.sh)"
                                : "");
      return false;
    }
    return true;
  }
  bool write(const char* text) {
    const std::size_t n = std::strlen(text);
    return ::pwrite(fd_, text, n, 0) == static_cast<ssize_t>(n);
  }
  /// The value attribute: 0, 1, or -1 on failure.
  int read_bit() {
    char c[4];
    const ssize_t n = ::pread(fd_, c, sizeof c, 0);
    return n > 0 ? (c[0] == '1' ? 1 : 0) : -1;
  }
  [[nodiscard]] const std::string& error() const { return error_; }
  [[nodiscard]] const std::string& path() const { return path_; }

 private:
  int fd_ = -1;
  std::string path_;
  std::string error_;
};

}  // namespace bodyschema::hal::gpiod::sim
