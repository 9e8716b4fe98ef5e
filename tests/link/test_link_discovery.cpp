// Discovery options of the link: unicast peers, no multicast, a bind address,
// as text (parse_peer), as LinkOptions (validate) and as command-line flags
// (cli.hpp), each bad input refused with the option and the text named.

#include <gtest/gtest.h>

#include <CLI/CLI.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "telemill/link/cli.hpp"
#include "telemill/link/link_options.hpp"

using namespace telemill::link;

namespace {

// The message of the invalid_argument `f` throws, or "" when it throws none.
template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return {};
}

LinkOptions parse_flags(std::vector<std::string> args) {
  CLI::App app;
  LinkFlags flags;
  add_link_flags(app, flags);
  std::vector<const char*> argv{"test"};
  for (const auto& a : args) argv.push_back(a.c_str());
  app.parse(static_cast<int>(argv.size()), argv.data());
  return to_options(flags);
}

}  // namespace

TEST(LinkDiscovery, PeersWithAndWithoutPort) {
  const PeerLocator a = parse_peer("10.231.1.2", "--peer");
  EXPECT_EQ(a.address_text(), "10.231.1.2");
  EXPECT_EQ(a.port, 0);
  const PeerLocator b = parse_peer("192.168.0.254:7412", "--peer");
  EXPECT_EQ(b.address[0], 192);
  EXPECT_EQ(b.address[3], 254);
  EXPECT_EQ(b.port, 7412);
  EXPECT_EQ(parse_peer("127.0.0.1:65535", "--peer").port, 65535);
  EXPECT_EQ(parse_peer("1.0.0.0:1", "--peer").port, 1);
}

TEST(LinkDiscovery, BadPeersAreRefusedNamingTheText) {
  for (const char* bad : {"", "10.231.1", "10.231.1.256", "10.231.1.2.3", "host.example", "a.b.c.d", "10.231.1.2:",
                          "10.231.1.2:0", "10.231.1.2:65536", "10.231.1.2:74x", "10.231.1.2:-1", " 10.231.1.2",
                          "10..1.2", "010.231.1.2", "0.0.0.0", "239.255.0.1", "255.255.255.255", "10.231.1.2:7412:1"}) {
    const std::string msg = error_of([&] { (void)parse_peer(bad, "--peer"); });
    ASSERT_FALSE(msg.empty()) << "accepted '" << bad << "'";
    EXPECT_NE(msg.find("--peer"), std::string::npos) << msg;
    if (*bad != '\0') {
      EXPECT_NE(msg.find(std::string("'") + bad + "'"), std::string::npos) << msg;
    }
  }
}

TEST(LinkDiscovery, BindAddressIsAnAddressWithoutPort) {
  EXPECT_EQ(parse_ipv4("10.231.2.1", "--bind").address_text(), "10.231.2.1");
  for (const char* bad : {"10.231.2.1:7400", "eth0", "10.231.2", "300.1.1.1"}) {
    const std::string msg = error_of([&] { (void)parse_ipv4(bad, "--bind"); });
    ASSERT_FALSE(msg.empty()) << "accepted '" << bad << "'";
    EXPECT_NE(msg.find("--bind"), std::string::npos) << msg;
    EXPECT_NE(msg.find(bad), std::string::npos) << msg;
  }
}

TEST(LinkDiscovery, ValidateChecksPeersAndTransport) {
  LinkOptions o;
  o.peers = {"10.231.1.2", "10.231.1.3:7410"};
  o.multicast = false;
  o.bind_address = "10.231.1.1";
  EXPECT_NO_THROW(o.validate());

  LinkOptions bad_peer = o;
  bad_peer.peers.push_back("10.231.1.x");
  EXPECT_NE(error_of([&] { bad_peer.validate(); }).find("'10.231.1.x'"), std::string::npos);

  LinkOptions bad_bind = o;
  bad_bind.bind_address = "10.231.1.1:1";
  EXPECT_NE(error_of([&] { bad_bind.validate(); }).find("'10.231.1.1:1'"), std::string::npos);

  // Shared memory reaches only this host: unicast settings there are a mistake.
  LinkOptions shm = o;
  shm.transport = TransportKind::shm;
  EXPECT_NE(error_of([&] { shm.validate(); }).find("shm"), std::string::npos);
  LinkOptions shm_multicast_off;
  shm_multicast_off.transport = TransportKind::shm;
  shm_multicast_off.multicast = false;
  EXPECT_FALSE(error_of([&] { shm_multicast_off.validate(); }).empty());
}

TEST(LinkDiscovery, FlagsRepeatAndDefaultToMulticast) {
  const LinkOptions plain = parse_flags({"--domain", "3"});
  EXPECT_TRUE(plain.peers.empty());
  EXPECT_TRUE(plain.multicast);
  EXPECT_TRUE(plain.bind_address.empty());

  const LinkOptions o = parse_flags(
      {"--peer", "10.231.1.2", "--domain", "3", "--peer", "10.231.2.2:7410", "--no-multicast", "--bind", "10.231.1.1"});
  ASSERT_EQ(o.peers.size(), 2u);
  EXPECT_EQ(o.peers[0], "10.231.1.2");
  EXPECT_EQ(o.peers[1], "10.231.2.2:7410");
  EXPECT_FALSE(o.multicast);
  EXPECT_EQ(o.bind_address, "10.231.1.1");
  EXPECT_EQ(o.domain_id, 3);
}

TEST(LinkDiscovery, OnePeerPerFlag) {
  // A second word after --peer is not a peer: it is left over, and CLI11 says so.
  EXPECT_THROW(parse_flags({"--peer", "10.231.1.2", "10.231.1.3"}), CLI::ParseError);
}

TEST(LinkDiscovery, BadFlagNamesTheFlagAndTheText) {
  const std::string msg = error_of([] { (void)parse_flags({"--peer", "10.231.1.2:99999"}); });
  EXPECT_NE(msg.find("--peer"), std::string::npos) << msg;
  EXPECT_NE(msg.find("'10.231.1.2:99999'"), std::string::npos) << msg;
  const std::string bind = error_of([] { (void)parse_flags({"--bind", "localhost"}); });
  EXPECT_NE(bind.find("--bind"), std::string::npos) << bind;
  EXPECT_NE(bind.find("'localhost'"), std::string::npos) << bind;
}
