// csv_probe MODE FILE: reads FILE with CsvReader (MODE fd: the descriptor constructor; stream: an ifstream) and
// prints "rows N" and the value of the first field of the last row, or "error: MESSAGE" after the rows read, exit 2.
// csv_probe write N: writes N bytes to standard output with write(2), 1000 at a time, and prints to stderr how
// many were written and the error that stopped it (the shim's write side).
// Run under the fault shim by csv_fault_test.
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <memory>
#include <string>

#include "maghead/csv.hpp"
#include "maghead/error.hpp"

int write_probe(std::size_t n) {
  char chunk[1000];
  std::memset(chunk, 'x', sizeof chunk);
  std::size_t done = 0;
  while (done < n) {
    const std::size_t want = std::min(sizeof chunk, n - done);
    const ssize_t got = ::write(1, chunk, want);
    if (got < 0) {
      std::fprintf(stderr, "wrote %zu then error: %s\n", done, std::strerror(errno));
      return 2;
    }
    done += static_cast<std::size_t>(got);
  }
  std::fprintf(stderr, "wrote %zu\n", done);
  return 0;
}

int main(int argc, char** argv) {
  if (argc == 3 && std::string(argv[1]) == "write") return write_probe(std::strtoull(argv[2], nullptr, 10));
  if (argc != 3) {
    std::fprintf(stderr, "usage: csv_probe fd|stream FILE\n");
    return 2;
  }
  const std::string mode = argv[1], path = argv[2];
  std::size_t rows = 0;
  std::string last;
  int fd = -1;
  std::ifstream in;
  try {
    std::unique_ptr<maghead::CsvReader> csv;
    if (mode == "fd") {
      fd = ::open(path.c_str(), O_RDONLY);
      csv = std::make_unique<maghead::CsvReader>(fd, path);
    } else {
      in.open(path, std::ios::binary);
      csv = std::make_unique<maghead::CsvReader>(in, path);
    }
    while (csv->next()) {
      ++rows;
      last = std::string(csv->field(0));
    }
    std::printf("rows %zu last %s\n", rows, last.c_str());
  } catch (const maghead::InputError& e) {
    std::printf("rows %zu last %s\nerror: %s\n", rows, last.c_str(), e.what());
    if (fd >= 0) ::close(fd);
    return 2;
  }
  if (fd >= 0) ::close(fd);
  return 0;
}
