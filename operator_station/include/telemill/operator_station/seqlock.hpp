#pragma once
// A single-writer, many-reader snapshot (a seqlock). The writer never waits;
// a reader retries when it catches the writer mid-update. The payload is kept
// in relaxed atomic words so that the concurrent copy is not a data race in
// the C++ memory model (a plain memcpy under a seqlock formally is one).
//
// Used to hand the virtual tool from the analysis loop to the haptic loop and
// the grip from the haptic loop to the analysis loop without any lock.

#include <array>
#include <atomic>
#include <cstdint>
#include <cstring>
#include <type_traits>

namespace telemill {

template <typename T>
class Seqlock {
  static_assert(std::is_trivially_copyable_v<T>, "Seqlock payload must be trivially copyable");
  static constexpr std::size_t kWords = (sizeof(T) + sizeof(std::uint64_t) - 1) / sizeof(std::uint64_t);

 public:
  Seqlock() { store(T{}); }
  explicit Seqlock(const T& initial) { store(initial); }

  // Writer side. Exactly one thread may call store().
  void store(const T& value) noexcept {
    std::array<std::uint64_t, kWords> buf{};
    std::memcpy(buf.data(), &value, sizeof(T));
    const std::uint64_t s = seq_.load(std::memory_order_relaxed);
    seq_.store(s + 1, std::memory_order_relaxed);  // odd: update in progress
    std::atomic_thread_fence(std::memory_order_release);
    for (std::size_t i = 0; i < kWords; ++i) words_[i].store(buf[i], std::memory_order_relaxed);
    seq_.store(s + 2, std::memory_order_release);
  }

  // Reader side. Returns false (and leaves `out` alone) when the writer kept
  // it busy for max_tries attempts; a caller in a loop then keeps its
  // previous copy. The writer holds the sequence odd for a few stores only.
  bool try_load(T& out, int max_tries = 64) const noexcept {
    std::array<std::uint64_t, kWords> buf{};
    for (int attempt = 0; attempt < max_tries; ++attempt) {
      const std::uint64_t s1 = seq_.load(std::memory_order_acquire);
      if ((s1 & 1u) != 0) continue;
      for (std::size_t i = 0; i < kWords; ++i) buf[i] = words_[i].load(std::memory_order_relaxed);
      std::atomic_thread_fence(std::memory_order_acquire);
      const std::uint64_t s2 = seq_.load(std::memory_order_relaxed);
      if (s1 == s2) {
        std::memcpy(static_cast<void*>(&out), buf.data(), sizeof(T));
        return true;
      }
    }
    return false;
  }

  T load() const noexcept {
    T out{};
    while (!try_load(out)) {
    }
    return out;
  }

  // Number of completed stores (even sequence / 2): lets a reader tell a
  // fresh value from one it has already seen.
  std::uint64_t version() const noexcept { return seq_.load(std::memory_order_acquire) / 2; }

 private:
  alignas(64) std::atomic<std::uint64_t> seq_{0};
  std::array<std::atomic<std::uint64_t>, kWords> words_{};
};

}  // namespace telemill
