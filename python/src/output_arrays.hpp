#pragma once
// Internal to the Python bindings: the memory of large output arrays (maghead.heading's columns).
#include <cstddef>

#include "common.hpp"

namespace maghead::python {

// Output arrays of at least this many bytes get memory of their own: whole 2 MiB huge pages, kept in a pool when
// the arrays are freed and reused by the next call. Fresh output is first touched by the conversion, and on a
// virtual machine every page fault is a trap into the hypervisor (measured on the benchmark's VM: ~25 us per 4 KiB
// page, so the 68 bytes of output per sample cost more than the computation; huge pages are granted only when
// the kernel has contiguous memory free). Smaller arrays come from numpy as usual. Checked again against plain
// numpy arrays in one run (maghead.heading on 1e6 samples, 41 calls of each interleaved, busy 2-core VM): median
// 77 ms with the pool, 105 ms without (minimum 56 against 72 ms).
constexpr std::size_t kLargeArrayBytes = std::size_t{4} << 20;
constexpr std::size_t kHugePage = std::size_t{2} << 20;
// Most memory the pool keeps after the arrays that used it are gone.
constexpr std::size_t kPoolMaxBytes = std::size_t{256} << 20;

/// A block of `bytes` (a multiple of kHugePage) from the pool, or new; throws std::bad_alloc. GIL held.
void* take_block(std::size_t bytes);
/// Returns a block to the pool (freed when the pool is full). GIL held.
void give_block(void* p, std::size_t bytes) noexcept;

struct Block {
  void* p;
  std::size_t bytes;
};

// A new (n,) array for the outputs (see kLargeArrayBytes); its memory returns to the pool with the array.
template <class T>
py::array_t<T> output_array(std::size_t n) {
  const std::size_t bytes = n * sizeof(T);
  if (bytes < kLargeArrayBytes) return py::array_t<T>(static_cast<py::ssize_t>(n));
  const std::size_t rounded = (bytes + kHugePage - 1) / kHugePage * kHugePage;
  auto* block = new Block{take_block(rounded), rounded};
  const py::capsule owner(block, [](void* q) {
    const auto* b = static_cast<Block*>(q);
    give_block(b->p, b->bytes);
    delete b;
  });
  return py::array_t<T>({static_cast<py::ssize_t>(n)}, {static_cast<py::ssize_t>(sizeof(T))}, static_cast<T*>(block->p),
                        owner);
}

}  // namespace maghead::python
