// The pool of huge-page blocks behind the large output arrays (output_arrays.hpp).
#include "output_arrays.hpp"

#include <cstdlib>
#include <new>
#include <utility>
#include <vector>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace maghead::python {

namespace {

// Freed output blocks by size. Only touched with the GIL held (allocation, and the capsule destructors).
struct BlockPool {
  std::vector<std::pair<std::size_t, void*>> blocks;
  std::size_t bytes = 0;
};
BlockPool& block_pool() {
  static auto* pool = new BlockPool();  // never destroyed: capsules may be freed during interpreter shutdown
  return *pool;
}

}  // namespace

void* take_block(std::size_t bytes) {
  BlockPool& pool = block_pool();
  for (auto it = pool.blocks.begin(); it != pool.blocks.end(); ++it) {
    if (it->first == bytes) {
      void* p = it->second;
      pool.bytes -= bytes;
      pool.blocks.erase(it);
      return p;
    }
  }
  void* p = std::aligned_alloc(kHugePage, bytes);
  if (p == nullptr) throw std::bad_alloc();
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  (void)madvise(p, bytes, MADV_HUGEPAGE);  // advice only: a refusal is harmless
#endif
  return p;
}

void give_block(void* p, std::size_t bytes) noexcept {
  BlockPool& pool = block_pool();
  if (pool.bytes + bytes > kPoolMaxBytes) {
    std::free(p);
    return;
  }
  try {
    pool.blocks.emplace_back(bytes, p);
    pool.bytes += bytes;
  } catch (...) {
    std::free(p);
  }
}

}  // namespace maghead::python
