#pragma once
// A bounded single-producer single-consumer ring: the hand-off between a
// real-time thread and another (transport to servo, loops to the recorder's
// writer). Storage is allocated once, at construction; push and pop never
// allocate, lock or block. A full ring refuses the push and the producer
// counts it (the machine's inbox overflow, the recorder's drops).

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <type_traits>

namespace telemill {

template <typename T>
class SpscRing {
  // Plain records (copying one cannot fail), so push and pop cannot throw.
  static_assert(std::is_copy_assignable_v<T> && std::is_trivially_destructible_v<T>, "SpscRing holds plain records");

 public:
  // capacity is rounded up to a power of two; throws when zero or absurd.
  explicit SpscRing(std::size_t capacity) {
    if (capacity == 0 || capacity > (std::size_t{1} << 30)) {
      throw std::invalid_argument("SpscRing capacity must be in [1, 2^30]");
    }
    std::size_t n = 1;
    while (n < capacity) n <<= 1;
    mask_ = n - 1;
    slots_ = std::make_unique<T[]>(n);
  }

  std::size_t capacity() const noexcept { return mask_ + 1; }

  bool try_push(const T& v) noexcept {
    const std::uint64_t head = head_.load(std::memory_order_relaxed);
    if (head - tail_cache_ > mask_) {
      tail_cache_ = tail_.load(std::memory_order_acquire);
      if (head - tail_cache_ > mask_) return false;
    }
    slots_[static_cast<std::size_t>(head) & mask_] = v;
    head_.store(head + 1, std::memory_order_release);
    return true;
  }

  bool try_pop(T& out) noexcept {
    const std::uint64_t tail = tail_.load(std::memory_order_relaxed);
    if (tail == head_cache_) {
      head_cache_ = head_.load(std::memory_order_acquire);
      if (tail == head_cache_) return false;
    }
    out = slots_[static_cast<std::size_t>(tail) & mask_];
    tail_.store(tail + 1, std::memory_order_release);
    return true;
  }

  // Approximate fill level (exact when called by either side while the other is idle).
  std::size_t size() const noexcept {
    return static_cast<std::size_t>(head_.load(std::memory_order_acquire) - tail_.load(std::memory_order_acquire));
  }

 private:
  std::size_t mask_{0};
  std::unique_ptr<T[]> slots_;
  alignas(64) std::atomic<std::uint64_t> head_{0};  // written by the producer
  std::uint64_t tail_cache_{0};                     // producer's view of tail
  alignas(64) std::atomic<std::uint64_t> tail_{0};  // written by the consumer
  std::uint64_t head_cache_{0};                     // consumer's view of head
};

}  // namespace telemill
