#include "io.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <ostream>

#include "maghead/error.hpp"

namespace maghead::cli {

namespace {
constexpr std::size_t kFileBuffer = std::size_t{1} << 20;
}  // namespace

FdOutBuf::FdOutBuf(int fd, std::size_t buffer_bytes) : fd_(fd), buf_(buffer_bytes) {
  setp(buf_.data(), buf_.data() + buf_.size());
}

FdOutBuf::~FdOutBuf() = default;

bool FdOutBuf::write_all(const char* p, std::size_t n) {
  if (errno_ != 0) return false;
  while (n > 0) {
    const ssize_t w = ::write(fd_, p, n);
    if (w < 0) {
      if (errno == EINTR) continue;
      errno_ = errno;
      return false;
    }
    p += w;
    n -= static_cast<std::size_t>(w);
  }
  return true;
}

int FdOutBuf::sync() {
  const auto n = static_cast<std::size_t>(pptr() - pbase());
  const bool ok = write_all(pbase(), n);
  setp(buf_.data(), buf_.data() + buf_.size());
  return ok ? 0 : -1;
}

FdOutBuf::int_type FdOutBuf::overflow(int_type c) {
  if (sync() != 0) return traits_type::eof();
  if (!traits_type::eq_int_type(c, traits_type::eof())) {
    *pptr() = traits_type::to_char_type(c);
    pbump(1);
  }
  return traits_type::not_eof(c);
}

std::streamsize FdOutBuf::xsputn(const char* s, std::streamsize n) {
  const auto room = static_cast<std::streamsize>(epptr() - pptr());
  if (n <= room) {
    std::memcpy(pptr(), s, static_cast<std::size_t>(n));
    pbump(static_cast<int>(n));
    return n;
  }
  if (sync() != 0) return 0;
  if (n < static_cast<std::streamsize>(buf_.size())) {
    std::memcpy(pptr(), s, static_cast<std::size_t>(n));
    pbump(static_cast<int>(n));
    return n;
  }
  return write_all(s, static_cast<std::size_t>(n)) ? n : 0;
}

std::string write_error_reason(const std::ostream& out) {
  if (const auto* fd = dynamic_cast<const FdOutBuf*>(out.rdbuf()); fd && fd->error() != 0)
    return std::strerror(fd->error());
  return "write failed";
}

void check_written(std::ostream& out, const std::string& name, bool flush) {
  if (flush && out) out.flush();
  if (!out) throw WriteError("cannot write " + name + ": " + write_error_reason(out));
}

void refuse_same_file(const std::string& input, const std::string& output, const char* option) {
  if (input.empty() || output.empty() || input == "-" || output == "-") return;
  struct stat in {
  }, out{};
  if (::stat(input.c_str(), &in) != 0 || ::stat(output.c_str(), &out) != 0) return;  // a new output file
  if (in.st_dev == out.st_dev && in.st_ino == out.st_ino)
    throw InputError(std::string(option) + " '" + output + "' is the same file as --input '" + input +
                     "': refused (writing it would destroy the input)");
}

bool is_live_input(const std::string& path) {
  struct stat st {};
  const int r = path == "-" ? ::fstat(STDIN_FILENO, &st) : ::stat(path.c_str(), &st);
  if (r != 0) return false;
  return S_ISFIFO(st.st_mode) || S_ISCHR(st.st_mode) || S_ISSOCK(st.st_mode);
}

Output::Output(const std::string& name, std::ostream& stdout_stream, bool to_stdout_when_empty) {
  if (name.empty() || name == "-") {
    name_ = kStdoutName;
    if (!name.empty() || to_stdout_when_empty) out_ = &stdout_stream;
    return;
  }
  name_ = name;
  fd_ = ::open(name.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
  if (fd_ < 0) throw WriteError("cannot write " + name + ": " + std::strerror(errno));
  buf_ = std::make_unique<FdOutBuf>(fd_, kFileBuffer);
  file_ = std::make_unique<std::ostream>(buf_.get());
  out_ = file_.get();
}

Output::~Output() {
  // finish() not reached: an error is on its way; what is still buffered is dropped, the file closed.
  file_.reset();
  buf_.reset();
  if (fd_ >= 0) ::close(fd_);
}

void Output::check() {
  if (out_ && !*out_) throw WriteError("cannot write " + name_ + ": " + write_error_reason(*out_));
}

void Output::finish() {
  if (!out_) return;
  check_written(*out_, name_);
  if (fd_ >= 0) {
    const int fd = fd_;
    fd_ = -1;
    if (::close(fd) != 0) throw WriteError("cannot write " + name_ + ": " + std::strerror(errno));
  }
}

}  // namespace maghead::cli
