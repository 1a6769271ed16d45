// An allocator whose blocks start on a cache line and fill whole lines, for per-worker scratch
// buffers that the workers write concurrently: no two such buffers ever share a line.
#pragma once

#include <cstddef>
#include <new>

namespace amppi {

/// Cache-line size assumed for alignment and padding (64 bytes on x86-64 and most ARM cores;
/// std::hardware_destructive_interference_size is not ABI-stable, so it is fixed here).
inline constexpr std::size_t kCacheLine = 64;

/// std::allocator-compatible: allocate(n) returns kCacheLine-aligned storage rounded up to whole
/// lines, so a neighbouring heap block (another worker's buffer) cannot share its first or last
/// line. Without it two workers writing their noise buffers every rollout ping-pong the line
/// between cores (false sharing).
template <class T>
struct CacheAlignedAllocator {
  using value_type = T;  ///< What it allocates.

  CacheAlignedAllocator() noexcept = default;
  /// Rebinding copy: the allocator is stateless.
  template <class U>
  CacheAlignedAllocator(const CacheAlignedAllocator<U>& /*other*/) noexcept {}

  /// n objects' worth of storage, aligned to and padded to whole cache lines.
  [[nodiscard]] T* allocate(std::size_t n) {
    return static_cast<T*>(::operator new(padded_bytes(n), std::align_val_t{kCacheLine}));
  }
  /// Frees what allocate(n) returned.
  void deallocate(T* p, std::size_t n) noexcept {
    ::operator delete(p, padded_bytes(n), std::align_val_t{kCacheLine});
  }

  /// Always equal: any instance frees what another allocated.
  template <class U>
  bool operator==(const CacheAlignedAllocator<U>& /*other*/) const noexcept {
    return true;
  }

 private:
  static std::size_t padded_bytes(std::size_t n) {
    const std::size_t bytes = n * sizeof(T);
    return (bytes + kCacheLine - 1) / kCacheLine * kCacheLine;
  }
};

}  // namespace amppi
