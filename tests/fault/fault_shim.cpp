// fault_shim: an LD_PRELOAD library that makes read(2) and write(2) fail at chosen byte offsets, to test that
// every reader and writer of maghead reports I/O errors instead of taking them for the end of the data.
//
//   FAULT_READ_AT=N    reads on a descriptor return its first N bytes (the read that crosses N is cut short at N),
//                      then every further read fails
//   FAULT_WRITE_AT=N   the same for writes: N bytes are written, then writes fail
//   FAULT_ERRNO=E      the error: a number or one of EIO (default), ENOSPC, EPIPE, EBADF, EINTR, EAGAIN, EFBIG
//   FAULT_READ_FD=fd   only this descriptor (default: every descriptor)
//   FAULT_WRITE_FD=fd  only this descriptor (default: every descriptor except 2, so that messages still reach
//                      stderr)
//
// Counts are per descriptor, from its first read or write (a descriptor reopened after close() starts again).
// Intercepted: read, readv, write, writev, close (the calls libstdc++'s file buffers make). C stdio (printf,
// fwrite) writes through glibc's internal calls, which no preload can intercept.
#undef _FORTIFY_SOURCE  // the fortified inline wrappers of read() would clash with the definitions below
#include <dlfcn.h>
#include <sys/types.h>
#include <sys/uio.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdlib>
#include <cstring>

namespace {

constexpr int kMaxFd = 4096;

struct Direction {
  long long at = -1;  // fail from this byte on; -1: never
  int fd = -1;        // only this descriptor; -1: all (writes: all but 2)
  std::atomic<long long> done[kMaxFd] = {};
};

Direction g_read, g_write;
int g_errno = EIO;
std::atomic<bool> g_ready{false};

long long env_number(const char* name, long long fallback) {
  const char* v = std::getenv(name);
  if (!v || !*v) return fallback;
  char* end = nullptr;
  const long long x = std::strtoll(v, &end, 10);
  return (end && *end == '\0' && x >= 0) ? x : fallback;
}

int env_errno() {
  const char* v = std::getenv("FAULT_ERRNO");
  if (!v || !*v) return EIO;
  static const struct {
    const char* name;
    int value;
  } kNames[] = {{"EIO", EIO},     {"ENOSPC", ENOSPC}, {"EPIPE", EPIPE}, {"EBADF", EBADF},
                {"EINTR", EINTR}, {"EAGAIN", EAGAIN}, {"EFBIG", EFBIG}, {"EDQUOT", EDQUOT}};
  for (const auto& n : kNames)
    if (std::strcmp(v, n.name) == 0) return n.value;
  const long long x = env_number("FAULT_ERRNO", EIO);
  return x > 0 ? static_cast<int>(x) : EIO;
}

void init() {
  if (g_ready.load(std::memory_order_acquire)) return;
  g_read.at = env_number("FAULT_READ_AT", -1);
  g_read.fd = static_cast<int>(env_number("FAULT_READ_FD", -1));
  g_write.at = env_number("FAULT_WRITE_AT", -1);
  g_write.fd = static_cast<int>(env_number("FAULT_WRITE_FD", -1));
  g_errno = env_errno();
  g_ready.store(true, std::memory_order_release);
}

bool applies(const Direction& d, int fd, bool write) {
  if (d.at < 0 || fd < 0 || fd >= kMaxFd) return false;
  if (d.fd >= 0) return fd == d.fd;
  return !(write && fd == 2);
}

// How many of `n` bytes may pass on fd; -1: fail now (errno set).
long long allowance(Direction& d, int fd, size_t n, bool write) {
  init();
  if (!applies(d, fd, write)) return static_cast<long long>(n);
  const long long done = d.done[fd].load();
  if (done >= d.at) {
    errno = g_errno;
    return -1;
  }
  const long long left = d.at - done;
  return static_cast<long long>(n) < left ? static_cast<long long>(n) : left;
}

void account(Direction& d, int fd, ssize_t got, bool write) {
  if (got > 0 && applies(d, fd, write)) d.done[fd].fetch_add(got);
}

template <class F>
F next_symbol(const char* name) {
  return reinterpret_cast<F>(dlsym(RTLD_NEXT, name));
}

using ReadFn = ssize_t (*)(int, void*, size_t);
using WriteFn = ssize_t (*)(int, const void*, size_t);
using VecFn = ssize_t (*)(int, const struct iovec*, int);
using CloseFn = int (*)(int);

// readv/writev through a cut-down copy of the vector: only the first `limit` bytes.
ssize_t vec_call(VecFn real, int fd, const struct iovec* iov, int count, long long limit) {
  struct iovec cut[64];
  int k = 0;
  for (int i = 0; i < count && k < 64 && limit > 0; ++i) {
    const long long len =
        static_cast<long long>(iov[i].iov_len) < limit ? static_cast<long long>(iov[i].iov_len) : limit;
    cut[k].iov_base = iov[i].iov_base;
    cut[k].iov_len = static_cast<size_t>(len);
    limit -= len;
    ++k;
  }
  return real(fd, cut, k);
}

size_t vec_total(const struct iovec* iov, int count) {
  size_t n = 0;
  for (int i = 0; i < count; ++i) n += iov[i].iov_len;
  return n;
}

}  // namespace

extern "C" {

ssize_t read(int fd, void* buf, size_t n) {
  static const auto real = next_symbol<ReadFn>("read");
  const long long allow = allowance(g_read, fd, n, false);
  if (allow < 0) return -1;
  const ssize_t got = real(fd, buf, static_cast<size_t>(allow));
  account(g_read, fd, got, false);
  return got;
}

ssize_t write(int fd, const void* buf, size_t n) {
  static const auto real = next_symbol<WriteFn>("write");
  const long long allow = allowance(g_write, fd, n, true);
  if (allow < 0) return -1;
  const ssize_t got = real(fd, buf, static_cast<size_t>(allow));
  account(g_write, fd, got, true);
  return got;
}

ssize_t readv(int fd, const struct iovec* iov, int count) {
  static const auto real = next_symbol<VecFn>("readv");
  const size_t n = vec_total(iov, count);
  const long long allow = allowance(g_read, fd, n, false);
  if (allow < 0) return -1;
  const ssize_t got = static_cast<size_t>(allow) == n ? real(fd, iov, count) : vec_call(real, fd, iov, count, allow);
  account(g_read, fd, got, false);
  return got;
}

ssize_t writev(int fd, const struct iovec* iov, int count) {
  static const auto real = next_symbol<VecFn>("writev");
  const size_t n = vec_total(iov, count);
  const long long allow = allowance(g_write, fd, n, true);
  if (allow < 0) return -1;
  const ssize_t got = static_cast<size_t>(allow) == n ? real(fd, iov, count) : vec_call(real, fd, iov, count, allow);
  account(g_write, fd, got, true);
  return got;
}

int close(int fd) {
  static const auto real = next_symbol<CloseFn>("close");
  if (fd >= 0 && fd < kMaxFd) {
    g_read.done[fd].store(0);
    g_write.done[fd].store(0);
  }
  return real(fd);
}

}  // extern "C"
