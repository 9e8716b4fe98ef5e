#pragma once
// The setpoint stream's redundancy, as pure logic (no DDS):
// - the sender keeps the last N setpoints of the current session and sends
//   all of them in every sample, so a sample that is lost is covered by any
//   of the next N-1;
// - the receiver expands each sample and delivers each sequence number of a
//   session once, in increasing order, counting what it never saw.

#include <array>
#include <cstddef>
#include <cstdint>

#include "telemill/core/messages.hpp"

namespace telemill::link {

inline constexpr std::size_t kMaxHistory = 16;

// Sender side: a ring of the last `depth` setpoints of one session.
class SetpointHistory {
 public:
  explicit SetpointHistory(std::size_t depth) : depth_(depth < 1 ? 1 : (depth > kMaxHistory ? kMaxHistory : depth)) {}

  // Adds sp (and its write stamp). A different session empties the history
  // first and returns true, so the caller can retire the old DDS instance.
  bool push(const Setpoint& sp, std::int64_t write_time_ns) noexcept {
    const bool new_session = count_ == 0 || sp.session_id != session_;
    if (new_session) {
      count_ = 0;
      head_ = 0;
      session_ = sp.session_id;
    }
    items_[head_] = Item{sp, write_time_ns};
    head_ = (head_ + 1) % depth_;
    if (count_ < depth_) ++count_;
    const bool retire = new_session && had_session_;
    had_session_ = true;
    return retire;
  }

  std::size_t size() const noexcept { return count_; }
  std::size_t depth() const noexcept { return depth_; }
  std::uint64_t session() const noexcept { return session_; }
  // i = 0 is the oldest kept, size()-1 the newest.
  const Setpoint& at(std::size_t i, std::int64_t* write_time_ns = nullptr) const noexcept {
    const std::size_t idx = (head_ + depth_ - count_ + i) % depth_;
    if (write_time_ns != nullptr) *write_time_ns = items_[idx].write_time_ns;
    return items_[idx].sp;
  }

 private:
  struct Item {
    Setpoint sp{};
    std::int64_t write_time_ns{0};
  };
  std::size_t depth_;
  std::array<Item, kMaxHistory> items_{};
  std::size_t head_{0};
  std::size_t count_{0};
  std::uint64_t session_{0};
  bool had_session_{false};
};

// Receiver side: the last sequence number delivered for the few most recent
// (writer, session) pairs (a late sample of the previous session is still
// de-duplicated). Keyed by writer too, so a stranger's sample with the live
// session id and a sequence far ahead has a slot of its own and cannot make
// the live stream's next points look like duplicates.
class SequenceFilter {
 public:
  enum class Verdict : std::uint8_t { deliver, duplicate };

  // A stream at 1 kHz takes 17 minutes to advance this far, and a history
  // covers at most kMaxHistory points: a sample this far ahead of its own
  // stream (a flipped bit, a forged sample) is refused, not taken as a gap.
  static constexpr std::uint64_t kMaxPlausibleJump = std::uint64_t{1} << 20;

  // Whether a sample whose points run from `oldest` to `newest` (strictly
  // increasing) may be expanded: its span and its step beyond what this
  // writer's session last delivered are both plausible. Changes nothing, so
  // a refused sample neither advances the filter nor counts as missing.
  bool plausible(const Origin& writer, std::uint64_t session, std::uint64_t oldest,
                 std::uint64_t newest) const noexcept {
    if (newest < oldest || newest - oldest > kMaxPlausibleJump) return false;
    const Slot* s = find(writer, session);
    return s == nullptr || newest <= s->last_seq || newest - s->last_seq <= kMaxPlausibleJump;
  }

  // Whether this writer's session has delivered a point before: a sample
  // that opens a slot may be an old one written again (a repeat to a machine
  // that joined late, a replay), so its write stamps say nothing of the link.
  bool known(const Origin& writer, std::uint64_t session) const noexcept { return find(writer, session) != nullptr; }

  // `missing` is set to the number of sequence numbers skipped before `seq`
  // in its session (0 for the first point of a session).
  Verdict accept(const Origin& writer, std::uint64_t session, std::uint64_t seq, std::uint64_t& missing) noexcept {
    missing = 0;
    ++clock_;
    for (auto& s : slots_) {
      if (s.used && s.session == session && s.writer == writer) {
        s.last_use = clock_;
        if (seq <= s.last_seq) return Verdict::duplicate;
        // Bounded by plausible() in the link; clamped here too so that a
        // caller that skips it cannot make the count run away.
        missing = seq - s.last_seq - 1 > kMaxPlausibleJump ? kMaxPlausibleJump : seq - s.last_seq - 1;
        s.last_seq = seq;
        return Verdict::deliver;
      }
    }
    // A session not seen (recently): take the least recently used slot.
    Slot* victim = &slots_[0];
    for (auto& s : slots_) {
      if (!s.used) {
        victim = &s;
        break;
      }
      if (s.last_use < victim->last_use) victim = &s;
    }
    *victim = Slot{true, writer, session, seq, clock_};
    return Verdict::deliver;
  }

 private:
  struct Slot {
    bool used{false};
    Origin writer{};
    std::uint64_t session{0};
    std::uint64_t last_seq{0};
    std::uint64_t last_use{0};
  };
  const Slot* find(const Origin& writer, std::uint64_t session) const noexcept {
    for (const auto& s : slots_) {
      if (s.used && s.session == session && s.writer == writer) return &s;
    }
    return nullptr;
  }
  std::array<Slot, 8> slots_{};
  std::uint64_t clock_{0};
};

}  // namespace telemill::link
