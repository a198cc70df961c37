#pragma once
// A POSIX file descriptor (a file, a socket), closed on every path out.
#include <unistd.h>

#include <utility>

namespace kiln {

class Descriptor {
 public:
  explicit Descriptor(int fd) : fd_(fd) {}
  ~Descriptor() {
    if (fd_ >= 0) ::close(fd_);
  }
  Descriptor(Descriptor&& other) noexcept : fd_(other.release()) {}
  Descriptor(const Descriptor&) = delete;
  Descriptor& operator=(const Descriptor&) = delete;
  int get() const { return fd_; }
  int release() { return std::exchange(fd_, -1); }  // the caller closes it (and sees close's error)

 private:
  int fd_;
};

}  // namespace kiln
