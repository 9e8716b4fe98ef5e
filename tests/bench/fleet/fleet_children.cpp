#include "fleet_children.hpp"

#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastrtps/utils/IPLocator.h>
#include <poll.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "telemill/link/fleet_station.hpp"
#include "telemill/link/machine_link.hpp"
#include "telemill/link/parse.hpp"

namespace telemill::fleet {

namespace {

std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

struct NullInbox final : MachineInbox {
  void on_setpoint(const Setpoint&, MonoTime) noexcept override {}
  void on_command(const Command&, MonoTime) noexcept override {}
  void on_peer_alive(bool, MonoTime) noexcept override {}
};

// What the parent says on stdin, polled every `tick`: false once stdin is
// closed (or says quit); `on_mark` runs for each "mark" line.
template <class Mark>
bool serve_stdin(std::chrono::milliseconds tick, std::string& buf, Mark&& on_mark) {
  pollfd p{0, POLLIN, 0};
  if (poll(&p, 1, static_cast<int>(tick.count())) <= 0) return true;
  char tmp[256];
  const ssize_t n = read(0, tmp, sizeof tmp);
  if (n <= 0) return false;
  buf.append(tmp, static_cast<std::size_t>(n));
  for (auto pos = buf.find('\n'); pos != std::string::npos; pos = buf.find('\n')) {
    const std::string line = buf.substr(0, pos);
    buf.erase(0, pos + 1);
    if (line == "mark") on_mark();
    if (line == "quit") return false;
  }
  return true;
}

std::string arg(int argc, char** argv, const char* name) {
  for (int i = 0; i + 1 < argc; ++i) {
    if (std::string(argv[i]) == name) return argv[i + 1];
  }
  throw std::invalid_argument(std::string("child: missing ") + name);
}

// A machine site without the machine: the link, and status at 50 Hz from a
// thread of its own, as the site's status publisher does.
int run_site(int domain, std::uint32_t machine_id) {
  NullInbox inbox;
  link::LinkOptions o;
  o.domain_id = domain;
  o.machine_id = machine_id;
  link::MachineLink link(o, inbox);
  std::atomic<bool> stop{false};
  std::thread status([&] {
    MachineStatus st;
    st.machine_id = machine_id;
    st.state = MachineState::ready;
    st.at_rest = true;
    auto next = std::chrono::steady_clock::now();
    while (!stop.load(std::memory_order_acquire)) {
      st.machine_time_ns = now_ns();
      link.publish_status(st);
      next += std::chrono::milliseconds(20);
      std::this_thread::sleep_until(next);
    }
  });
  bool connected = false;
  std::string buf;
  for (;;) {
    if (!connected && link.wait_for_peer(std::chrono::nanoseconds(0))) {
      connected = true;
      std::printf("CONNECTED %lld\n", static_cast<long long>(now_ns()));
      std::fflush(stdout);
    }
    const bool more = serve_stdin(std::chrono::milliseconds(5), buf, [&] {
      std::printf("MARK %lld %llu\n", static_cast<long long>(now_ns()),
                  static_cast<unsigned long long>(link.stats().status_sent));
      std::fflush(stdout);
    });
    if (!more) break;
  }
  stop.store(true, std::memory_order_release);
  status.join();
  return 0;
}

std::vector<std::uint32_t> parse_ids(const std::string& text) {
  std::vector<std::uint32_t> ids;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    ids.push_back(static_cast<std::uint32_t>(link::parse_number(item, "--machines", 1, 1e6)));
  }
  return ids;
}

int run_station(int domain, const std::vector<std::uint32_t>& ids) {
  link::LinkOptions o;
  o.domain_id = domain;
  link::FleetStation fleet(o, ids);
  bool connected = false;
  std::string buf;
  for (;;) {
    if (!connected && fleet.connected()) {
      connected = true;
      std::printf("CONNECTED %lld\n", static_cast<long long>(now_ns()));
      std::fflush(stdout);
    }
    const bool more = serve_stdin(std::chrono::milliseconds(5), buf, [&] {
      std::uint64_t refused = 0;
      std::string counts;
      for (std::size_t i = 0; i < fleet.size(); ++i) {
        const link::FleetMachineView v = fleet.machine(i);
        refused += v.statuses_refused;
        counts.push_back(' ');
        counts.append(std::to_string(v.statuses_received));
      }
      std::printf("MARK %lld %llu%s\n", static_cast<long long>(now_ns()), static_cast<unsigned long long>(refused),
                  counts.c_str());
      std::fflush(stdout);
    });
    if (!more) break;
  }
  return 0;
}

// The Discovery Server, as `fastdds discovery -i 0 -l 127.0.0.1 -p P` runs
// it: server id 0's GUID prefix, which ROS_DISCOVERY_SERVER=127.0.0.1:P makes
// every client look for, on UDPv4 only (the link's clients use UDPv4 only).
int run_server(int domain, int port) {
  namespace dds = eprosima::fastdds::dds;
  using eprosima::fastrtps::rtps::DiscoveryProtocol_t;
  using eprosima::fastrtps::rtps::IPLocator;
  using eprosima::fastrtps::rtps::Locator_t;
  dds::DomainParticipantQos q;
  q.name("telemill-fleet-discovery-server");
  auto& builtin = q.wire_protocol().builtin;
  builtin.discovery_config.discoveryProtocol = DiscoveryProtocol_t::SERVER;
  std::istringstream("44.53.00.5f.45.50.52.4f.53.49.4d.41") >> q.wire_protocol().prefix;
  Locator_t loc(LOCATOR_KIND_UDPv4, static_cast<std::uint32_t>(port));
  IPLocator::setIPv4(loc, 127, 0, 0, 1);
  builtin.metatrafficUnicastLocatorList.push_back(loc);
  q.transport().use_builtin_transports = false;
  q.transport().user_transports.push_back(std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>());
  auto* factory = dds::DomainParticipantFactory::get_instance();
  struct Deleter {
    void operator()(dds::DomainParticipant* p) const {
      dds::DomainParticipantFactory::get_instance()->delete_participant(p);
    }
  };
  std::unique_ptr<dds::DomainParticipant, Deleter> server(
      factory->create_participant(static_cast<dds::DomainId_t>(domain), q));
  if (!server) {
    std::fprintf(stderr, "bench_fleet: cannot create the discovery server on 127.0.0.1:%d (port in use?)\n", port);
    return 1;
  }
  std::printf("CONNECTED %lld\n", static_cast<long long>(now_ns()));
  std::fflush(stdout);
  std::string buf;
  while (serve_stdin(std::chrono::milliseconds(100), buf, [&] {
    std::printf("MARK %lld\n", static_cast<long long>(now_ns()));
    std::fflush(stdout);
  })) {
  }
  return 0;
}

}  // namespace

int child_main(int argc, char** argv) {
  try {
    if (argc < 1) throw std::invalid_argument("child: no role");
    const std::string role = argv[0];
    const int domain = static_cast<int>(link::parse_number(arg(argc, argv, "--domain"), "--domain", 0, 232));
    if (role == "site") {
      return run_site(domain,
                      static_cast<std::uint32_t>(link::parse_number(arg(argc, argv, "--machine-id"), "id", 1, 1e6)));
    }
    if (role == "station") return run_station(domain, parse_ids(arg(argc, argv, "--machines")));
    if (role == "server") {
      return run_server(domain, static_cast<int>(link::parse_number(arg(argc, argv, "--port"), "--port", 1, 65535)));
    }
    throw std::invalid_argument("child: unknown role '" + role + "'");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_fleet child: %s\n", e.what());
    return 1;
  }
}

}  // namespace telemill::fleet
