#pragma once
// A bounded single-producer single-consumer ring: the hand-off from a
// transport thread to the servo thread without locks or allocation. The
// storage lives inside the object, so the owner decides (at set-up) where the
// memory is; push and pop never allocate.

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>

namespace telemill::machine_site {

template <typename T, std::size_t N>
class SpscRing {
  static_assert(N >= 2 && (N & (N - 1)) == 0, "capacity must be a power of two");

 public:
  static constexpr std::size_t capacity = N;

  // Producer side. False (and nothing stored) when the ring is full.
  bool try_push(const T& v) noexcept {
    const std::uint64_t head = head_.load(std::memory_order_relaxed);
    const std::uint64_t tail = tail_.load(std::memory_order_acquire);
    if (head - tail >= N) return false;
    buf_[static_cast<std::size_t>(head & (N - 1))] = v;
    head_.store(head + 1, std::memory_order_release);
    return true;
  }

  // Consumer side. False when empty.
  bool try_pop(T& out) noexcept {
    const std::uint64_t tail = tail_.load(std::memory_order_relaxed);
    const std::uint64_t head = head_.load(std::memory_order_acquire);
    if (head == tail) return false;
    out = buf_[static_cast<std::size_t>(tail & (N - 1))];
    tail_.store(tail + 1, std::memory_order_release);
    return true;
  }

  // Either side; exact only when the other side is quiet.
  std::size_t size_approx() const noexcept {
    const std::uint64_t head = head_.load(std::memory_order_acquire);
    const std::uint64_t tail = tail_.load(std::memory_order_acquire);
    return static_cast<std::size_t>(head - tail);
  }

 private:
  // Separate cache lines: producer and consumer do not false-share.
  alignas(64) std::atomic<std::uint64_t> head_{0};
  alignas(64) std::atomic<std::uint64_t> tail_{0};
  alignas(64) std::array<T, N> buf_{};
};

}  // namespace telemill::machine_site
