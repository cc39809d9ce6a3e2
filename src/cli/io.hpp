#pragma once
// Internal: the CLI's streams. Every write is checked (a failed write, flush or close is an error with the OS
// reason, exit 2); "-" is standard input for --input and standard output for --output; --output onto --input is
// refused before anything is opened for writing.
#include <iosfwd>
#include <memory>
#include <streambuf>
#include <string>
#include <vector>

#include "maghead/error.hpp"

namespace maghead::cli {

/// A failed write, flush or close of an output: "cannot write NAME: REASON" (exit 2).
class WriteError : public InputError {
 public:
  using InputError::InputError;
};

/// The name of standard output and input in messages.
inline constexpr const char* kStdoutName = "<stdout>";
inline constexpr const char* kStdinName = "<stdin>";

/// A buffered output stream buffer over a file descriptor (apps/maghead uses it for standard output) that keeps
/// the errno of the first failed write, so that the message can give the OS reason. Not closed at destruction.
class FdOutBuf : public std::streambuf {
 public:
  explicit FdOutBuf(int fd, std::size_t buffer_bytes = std::size_t{1} << 16);
  ~FdOutBuf() override;
  FdOutBuf(const FdOutBuf&) = delete;
  FdOutBuf& operator=(const FdOutBuf&) = delete;
  /// errno of the first failed write; 0 while every write succeeded.
  int error() const { return errno_; }

 protected:
  int_type overflow(int_type c) override;
  std::streamsize xsputn(const char* s, std::streamsize n) override;
  int sync() override;

 private:
  bool write_all(const char* p, std::size_t n);
  int fd_;
  int errno_ = 0;
  std::vector<char> buf_;
};

/// The OS reason of a failed stream ("No space left on device"), or "write failed" when unknown.
std::string write_error_reason(const std::ostream& out);

/// Throws WriteError "cannot write NAME: REASON" when `out` has failed; flushes first when `flush`.
void check_written(std::ostream& out, const std::string& name, bool flush = true);

/// Refuses (InputError) an output that is the same file as the input (same device and inode, through links too).
/// `option` names the output in the message ("--output"). "-" and empty names are never the same file.
void refuse_same_file(const std::string& input, const std::string& output, const char* option = "--output");

/// True when `path` ("-": standard input) is a pipe, FIFO, socket or terminal: read as data arrives, each result
/// written as soon as it is computed.
bool is_live_input(const std::string& path);

/// The --output of a command: a file (opened after every check, written with write(2) through a 1 MiB buffer, so
/// that a failure has its OS reason), or the command's
/// standard output when the name is empty or "-". finish() flushes and closes; every failure throws WriteError
/// "cannot write NAME: REASON".
class Output {
 public:
  /// `to_stdout_when_empty`: with no name, write to `stdout_stream` (else there is no output: stream() is null).
  Output(const std::string& name, std::ostream& stdout_stream, bool to_stdout_when_empty = true);
  std::ostream* stream() { return out_; }
  const std::string& name() const { return name_; }
  bool is_stdout() const { return out_ != nullptr && !file_; }
  ~Output();
  Output(const Output&) = delete;
  Output& operator=(const Output&) = delete;
  /// Throws if a write has failed so far (without flushing).
  void check();
  /// Flushes (and closes a file); throws on failure.
  void finish();

 private:
  std::string name_;
  int fd_ = -1;
  std::unique_ptr<FdOutBuf> buf_;
  std::unique_ptr<std::ostream> file_;
  std::ostream* out_ = nullptr;
};

}  // namespace maghead::cli
