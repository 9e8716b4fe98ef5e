#pragma once
// The processes bench_fleet starts, each one DDS participant (the same binary
// started with --child ROLE). Each talks to the parent by lines:
//   stdout "CONNECTED <ns>"  when it has matched all it should (CLOCK_MONOTONIC)
//   stdin  "mark"            -> stdout "MARK <ns> <counts...>" (site: statuses sent;
//                               station: statuses refused, then received per machine)
//   stdin closed             -> the process ends its participant and exits 0

namespace telemill::fleet {

// argv after "--child": site --domain D --machine-id K | station --domain D --machines 1,6,11
// | server --domain D --port P. Returns the exit code.
int child_main(int argc, char** argv);

}  // namespace telemill::fleet
