#pragma once
// Internal: the staged reader of the CLI. Reading (split, parse, model positions) and computing (estimator,
// formatting, writing) run on two threads joined by a bounded queue of batches (a pool of `batches` objects:
// constant memory), or in turn on one thread (--threads 1); the consumer sees the batches in input order either
// way, so the output is the same byte for byte.
//
// A read error (an exception from `fill`) does not lose what was read: the batch being filled when it happened
// (its rows before the error) and every batch before it are consumed first, then the error is rethrown.
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <exception>
#include <memory>
#include <mutex>
#include <thread>

namespace maghead::cli {

/// A blocking queue of batches; close() wakes every waiter and makes pop() return null once empty.
template <class Batch>
class BatchQueue {
 public:
  void push(std::unique_ptr<Batch> b) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      items_.push_back(std::move(b));
    }
    ready_.notify_one();
  }
  std::unique_ptr<Batch> pop() {
    std::unique_lock<std::mutex> lock(mutex_);
    ready_.wait(lock, [this] { return !items_.empty() || closed_; });
    if (items_.empty()) return nullptr;
    auto b = std::move(items_.front());
    items_.pop_front();
    return b;
  }
  void close() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      closed_ = true;
    }
    ready_.notify_all();
  }

 private:
  std::mutex mutex_;
  std::condition_variable ready_;
  std::deque<std::unique_ptr<Batch>> items_;
  bool closed_ = false;
};

/// Runs fill / consume over the input. `fill(Batch&)` refills a batch and returns false once the input has ended
/// and the batch is empty; `consume(const Batch&)` computes and writes it. threads: 1 (in turn) or 2 (reading on
/// a second thread). Exceptions: from consume, rethrown at once (the reader stops at its next batch); from fill,
/// rethrown after the rows read before it were consumed.
template <class Batch, class Fill, class Consume>
void run_staged(int threads, std::size_t batches, Fill&& fill, Consume&& consume) {
  if (threads <= 1) {
    Batch batch;
    while (true) {
      bool more = false;
      try {
        more = fill(batch);
      } catch (...) {
        consume(batch);
        throw;
      }
      if (!more) return;
      consume(batch);
    }
  }
  BatchQueue<Batch> free, full;
  for (std::size_t i = 0; i < batches; ++i) free.push(std::make_unique<Batch>());
  std::exception_ptr reader_error;
  std::thread reader([&] {
    while (auto b = free.pop()) {
      try {
        if (!fill(*b)) break;
      } catch (...) {
        reader_error = std::current_exception();
        full.push(std::move(b));  // the rows read before the error
        break;
      }
      full.push(std::move(b));
    }
    full.close();
  });
  try {
    while (auto b = full.pop()) {
      consume(*b);
      free.push(std::move(b));
    }
  } catch (...) {
    free.close();  // the reader stops at its next batch
    reader.join();
    throw;
  }
  reader.join();
  if (reader_error) std::rethrow_exception(reader_error);
}

}  // namespace maghead::cli
