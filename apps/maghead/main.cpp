#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <iostream>
#include <string>
#include <vector>

#include "cli.hpp"
#include "io.hpp"

int main(int argc, char** argv) {
  std::ios::sync_with_stdio(false);
  const std::vector<std::string> args(argv + 1, argv + argc);
  // Standard output through write(2), so that a failed write (a full disk, a closed descriptor) is reported with
  // its reason and the exit code says so (cli::run flushes and checks it). A closed standard output stays closed
  // for our writes (EBADF), and descriptor 1 is taken by /dev/null so that no file the command opens gets it.
  int out_fd = STDOUT_FILENO;
  if (::fcntl(STDOUT_FILENO, F_GETFD) == -1 && errno == EBADF) {
    out_fd = -1;
    const int reserved = ::open("/dev/null", O_RDONLY | O_CLOEXEC);  // the lowest free descriptor: 1 (or 0)
    static_cast<void>(reserved);
  }
  maghead::cli::FdOutBuf out_buf(out_fd);
  std::ostream out(&out_buf);
  return maghead::cli::run(args, out, std::cerr);
}
