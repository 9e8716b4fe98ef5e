// bench_link_codec: the CPU cost of the link's per-sample work, with Google
// Benchmark: building a redundancy batch, encoding it, decoding it through
// the guarded type, validating and expanding it, and the loop-side hand-off.

#include <benchmark/benchmark.h>

#include "telemill/link/convert.hpp"
#include "telemill/link/guarded_types.hpp"
#include "telemill/link/mpsc_queue.hpp"
#include "telemill/link/redundancy.hpp"

using namespace telemill;
using namespace telemill::link;

namespace {

telemill_idl::SetpointBatch make_batch(std::size_t n) {
  SetpointHistory h(n);
  Setpoint sp;
  sp.machine_id = 1;
  sp.session_id = 1;
  sp.period_ns = 1'000'000;
  for (std::uint64_t i = 0; i < 32; ++i) {
    sp.sequence = i;
    h.push(sp, 0);
  }
  telemill_idl::SetpointBatch b;
  b.machine_id(1);
  b.session_id(1);
  b.count(static_cast<std::uint8_t>(h.size()));
  for (std::size_t i = 0; i < h.size(); ++i) to_wire(h.at(i), 0, b.history()[i]);
  return b;
}

void BM_BuildBatch(benchmark::State& st) {
  SetpointHistory h(static_cast<std::size_t>(st.range(0)));
  telemill_idl::SetpointBatch b;
  Setpoint sp;
  sp.session_id = 1;
  std::uint64_t seq = 0;
  for (auto _ : st) {
    sp.sequence = seq++;
    h.push(sp, 0);
    b.count(static_cast<std::uint8_t>(h.size()));
    for (std::size_t i = 0; i < h.size(); ++i) to_wire(h.at(i), 0, b.history()[i]);
    benchmark::DoNotOptimize(b);
  }
}
BENCHMARK(BM_BuildBatch)->Arg(1)->Arg(8)->Arg(16);

void BM_EncodeBatch(benchmark::State& st) {
  auto b = make_batch(16);
  GuardedSetpointBatchType t;
  eprosima::fastrtps::rtps::SerializedPayload_t p(t.m_typeSize);
  for (auto _ : st) {
    t.serialize(&b, &p);
    benchmark::DoNotOptimize(p.data);
  }
}
BENCHMARK(BM_EncodeBatch);

void BM_DecodeValidateExpand(benchmark::State& st) {
  auto b = make_batch(16);
  GuardedSetpointBatchType t;
  eprosima::fastrtps::rtps::SerializedPayload_t p(t.m_typeSize);
  t.serialize(&b, &p);
  telemill_idl::SetpointBatch out;
  std::uint64_t delivered = 0;
  for (auto _ : st) {
    SequenceFilter f;
    t.deserialize(&p, &out);
    if (check_batch(out, 1) == WireError::none) {
      for (std::size_t i = 0; i < out.count(); ++i) {
        std::uint64_t missing = 0;
        Setpoint sp;
        if (f.accept(telemill::Origin{}, out.session_id(), out.history()[i].seq_no(), missing) == SequenceFilter::Verdict::deliver) {
          (void)from_wire(out.history()[i], 1, 1, sp);
          ++delivered;
        }
      }
    }
    benchmark::DoNotOptimize(delivered);
  }
}
BENCHMARK(BM_DecodeValidateExpand);

void BM_LoopHandoff(benchmark::State& st) {
  static BoundedQueue<Setpoint, 256> q;
  Setpoint sp, out;
  for (auto _ : st) {
    q.try_push(sp);
    q.try_pop(out);
    benchmark::DoNotOptimize(out);
  }
}
BENCHMARK(BM_LoopHandoff);

}  // namespace

BENCHMARK_MAIN();
