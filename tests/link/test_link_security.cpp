// DDS Security on the link, between real processes: the credential checks
// name what is wrong; a running machine_site, secured, with a live secured
// station stream, is attacked by participants holding no identity, a valid
// identity without permission for it, a station identity granted another
// machine, its own machine identity posing as a station, an observer trying
// to write, forged permissions signed by a CA of the attacker's own, and a
// revoked station identity;
// none moves it, changes its state, fakes its peer, or reads its data; and a
// loopback capture of a secured run shows no setpoint coordinate in clear
// while the same capture of an insecure run does.
// The same attack on an --insecure machine site succeeds (the control).
// Domains 181-191 (the other link tests use 110-129, the latency benchmark 140-179).

#include <gtest/gtest.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "secured_scenario.hpp"
#include "telemill/link/link_options.hpp"
#include "telemill/link/security.hpp"
#include "telemill/link/station_link.hpp"

using namespace telemill::link;
using namespace std::chrono_literals;
using telemill::link::test::Child;
using telemill::link::test::MachineAndStation;
using telemill::link::test::pki;
using telemill::link::test::read_all;
namespace fs = std::filesystem;

namespace {

fs::path scratch() {
  static const fs::path p = fs::temp_directory_path() / ("telemill-sec-" + std::to_string(::getpid()));
  return p;
}

// One PKI per test process: the legitimate one and a rogue one whose
// permissions CA the attacker owns.
class Pki : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    fs::remove_all(scratch());
    const std::string d = (scratch() / "pki").string();
    const std::string r = (scratch() / "rogue").string();
    ASSERT_EQ(pki("init " + d), 0);
    ASSERT_EQ(pki("add " + d + " --role machine --name mach-m1 --machines 1"), 0);
    ASSERT_EQ(pki("add " + d + " --role station --name st-m1 --machines 1"), 0);
    ASSERT_EQ(pki("add " + d + " --role station --name st-m2 --machines 2"), 0);
    ASSERT_EQ(pki("add " + d + " --role observer --name obs-m1 --machines 1"), 0);
    ASSERT_EQ(pki("add " + d + " --role station --name nobody --machines 3"), 0);
    ASSERT_EQ(pki("add " + d + " --role station --name revoked --machines 1"), 0);
    ASSERT_EQ(pki("revoke " + d + " revoked"), 0);
    ASSERT_EQ(pki("init " + r), 0);
    // Station rights for the observer's subject, signed by the rogue CA.
    ASSERT_EQ(pki("add " + r + " --role station --name obs-m1 --machines 1"), 0);
  }
  static void TearDownTestSuite() { fs::remove_all(scratch()); }
  static std::string dir() { return (scratch() / "pki").string(); }
  static std::string rogue() { return (scratch() / "rogue").string(); }
  static SecurityFiles files(const std::string& name) {
    SecurityOptions o;
    o.dir = dir();
    o.identity = name;
    return resolve_security_files(o);
  }
  static std::string check_error(const SecurityFiles& f, std::uint32_t machine_id = 1) {
    try {
      check_security_files(f, 181, machine_id);
    } catch (const std::exception& e) {
      return e.what();
    }
    return {};
  }
};

// ------------------------------------------------------------ the options

TEST(LinkSecurityOptions, TheChoiceIsExplicitAndOneOnly) {
  LinkOptions o;
  EXPECT_FALSE(o.secured()) << "the library default is unsecured (tests build LinkOptions by hand)";
  try {
    require_security_choice(o);
    ADD_FAILURE() << "neither --security nor --insecure was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("deploy/telemill pki"), std::string::npos) << e.what();
  }
  o.insecure = true;
  EXPECT_NO_THROW(require_security_choice(o));
  o.security.dir = "creds";
  o.security.identity = "st";
  EXPECT_THROW(o.validate(), std::invalid_argument) << "--insecure together with --security";
  o.insecure = false;
  EXPECT_NO_THROW(o.validate());
  EXPECT_NO_THROW(require_security_choice(o));
  LinkOptions no_identity;
  no_identity.security.dir = "creds";
  EXPECT_THROW(no_identity.validate(), std::invalid_argument);
}

TEST(LinkSecurityOptions, PropertiesSwitchOnAllThreePlugins) {
  SecurityFiles f{"/a/ca.pem", "/a/c.pem", "/a/k.pem", "/a/crl.pem", "/a/pca.pem", "/a/g.smime", "/a/p.smime"};
  const auto props = security_properties(f);
  auto value = [&](const std::string& key) {
    for (const auto& [k, v] : props) {
      if (k == key) return v;
    }
    return std::string("(none)");
  };
  EXPECT_EQ(value("dds.sec.auth.plugin"), "builtin.PKI-DH");
  EXPECT_EQ(value("dds.sec.access.plugin"), "builtin.Access-Permissions");
  EXPECT_EQ(value("dds.sec.crypto.plugin"), "builtin.AES-GCM-GMAC");
  EXPECT_EQ(value("dds.sec.auth.builtin.PKI-DH.identity_crl"), "file:///a/crl.pem");
  EXPECT_EQ(value("dds.sec.access.builtin.Access-Permissions.governance"), "file:///a/g.smime");
  EXPECT_EQ(props.size(), 10u);
}

// ------------------------------------------------------------ the checks

TEST_F(Pki, ValidCredentialsPassTheChecks) {
  EXPECT_EQ(check_error(files("mach-m1")), "");
  EXPECT_EQ(check_error(files("st-m1")), "");
  EXPECT_EQ(certificate_subject(files("st-m1").certificate), "CN=st-m1,O=telemill");
}

TEST_F(Pki, EachBadCredentialIsNamed) {
  // A grant for another machine's partition.
  EXPECT_NE(check_error(files("st-m2")).find("missing grant for this partition"), std::string::npos)
      << check_error(files("st-m2"));
  // Another identity's permissions: the subjects differ.
  SecurityFiles swapped = files("st-m1");
  swapped.permissions = files("st-m2").permissions;
  EXPECT_NE(check_error(swapped).find("subject mismatch"), std::string::npos) << check_error(swapped);
  // Permissions signed by a CA the participant holds the key of.
  SecurityFiles forged = files("obs-m1");
  forged.permissions = rogue() + "/identities/obs-m1/permissions.smime";
  EXPECT_NE(check_error(forged).find("bad signature"), std::string::npos) << check_error(forged);
  SecurityFiles forged_gov = files("st-m1");
  forged_gov.governance = rogue() + "/governance.smime";
  EXPECT_NE(check_error(forged_gov).find("bad signature"), std::string::npos) << check_error(forged_gov);
  // A certificate of another identity CA.
  SecurityFiles foreign = files("st-m1");
  foreign.certificate = rogue() + "/identities/obs-m1/cert.pem";
  foreign.private_key = rogue() + "/identities/obs-m1/key.pem";
  EXPECT_NE(check_error(foreign).find("not accepted by the identity CA"), std::string::npos) << check_error(foreign);
  // A key of another identity.
  SecurityFiles wrong_key = files("st-m1");
  wrong_key.private_key = files("st-m2").private_key;
  EXPECT_NE(check_error(wrong_key).find("does not belong"), std::string::npos) << check_error(wrong_key);
  // A missing file.
  SecurityFiles missing = files("st-m1");
  missing.governance = dir() + "/no-such.smime";
  EXPECT_NE(check_error(missing).find("does not exist"), std::string::npos) << check_error(missing);
  // A directory without the identity named.
  SecurityOptions no_id;
  no_id.dir = dir();
  EXPECT_THROW(resolve_security_files(no_id), std::invalid_argument);
}

TEST_F(Pki, ExpiredAndRevokedIdentitiesAreNamed) {
  ASSERT_EQ(pki("add " + dir() + " --role station --name short --machines 1 --days 0"), 0);
  std::this_thread::sleep_for(1100ms);
  EXPECT_NE(check_error(files("short")).find("expired"), std::string::npos) << check_error(files("short"));
  ASSERT_EQ(pki("add " + dir() + " --role station --name gone --machines 1"), 0);
  EXPECT_EQ(check_error(files("gone")), "");
  ASSERT_EQ(pki("revoke " + dir() + " gone"), 0);
  EXPECT_NE(check_error(files("gone")).find("revoked"), std::string::npos) << check_error(files("gone"));
  EXPECT_EQ(check_error(files("st-m1")), "") << "revoking one identity touched another";
}

TEST_F(Pki, BinariesRefuseALinkWithoutSecurityOrInsecure) {
  Child peer({TELEMILL_LINK_PEER, "--role", "machine", "--domain", "181", "--duration", "1"});
  ASSERT_TRUE(peer.started());
  EXPECT_EQ(peer.wait_exit(10s), 2);
  const std::string log = (scratch() / "machine_site.log").string();
  const std::string cmd =
      std::string(TELEMILL_MACHINE_SITE) + " --link dds --domain 181 --duration 1 > " + log + " 2>&1";
  const int rc = std::system(cmd.c_str());
  EXPECT_NE(WEXITSTATUS(rc), 0);
  const std::string text = read_all(log);
  EXPECT_NE(text.find("deploy/telemill pki"), std::string::npos) << text;
  // A secured start that fails says why, before DDS is asked.
  Child bad({TELEMILL_LINK_PEER, "--role", "machine", "--domain", "181", "--duration", "1", "--security", dir(),
             "--identity", "st-m2", "--machine-id", "1"});
  EXPECT_EQ(bad.wait_exit(10s), 2);
}

struct QuietStation final : telemill::StationInbox {
  void on_status(const telemill::MachineStatus&, telemill::MonoTime) noexcept override {}
  void on_ack(const telemill::CommandAck&, telemill::MonoTime) noexcept override {}
  void on_peer_alive(bool, telemill::MonoTime) noexcept override {}
};

TEST_F(Pki, AnIdentityOfTheWrongRoleIsNamed) {
  LinkOptions o;
  o.domain_id = 181;
  o.security.dir = dir();
  o.security.identity = "mach-m1";  // a machine's identity for a station endpoint
  QuietStation inbox;
  try {
    StationLink link(o, inbox);
    ADD_FAILURE() << "a station endpoint was built on a machine identity";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("grant no right to publish telemill/setpoints in telemill/m1"),
              std::string::npos)
        << e.what();
  }
}

// ------------------------------------------------------------ the attacks

struct Attack {
  const char* name;
  std::vector<std::string> credentials;  // for the attacker peer
  const char* side;
  bool may_read;  // an observer is granted the status and heartbeats
};

class Attacked : public Pki, public ::testing::WithParamInterface<int> {};

std::vector<Attack> attacks(const std::string& d, const std::string& r) {
  return {
      {"no_identity", {"--insecure"}, "all", false},
      {"identity_without_permission", {"--security", d, "--identity", "nobody"}, "all", false},
      {"station_of_another_machine", {"--security", d, "--identity", "st-m2"}, "all", false},
      {"machine_posing_as_station", {"--security", d, "--identity", "mach-m1"}, "station", false},
      {"observer_writing", {"--security", d, "--identity", "obs-m1"}, "station", true},
      {"forged_permissions",
       {"--security", d, "--identity", "obs-m1", "--permissions-ca", r + "/permissions_ca.pem", "--governance",
        r + "/governance.smime", "--permissions", r + "/identities/obs-m1/permissions.smime"},
       "all",
       false},
      // Revoked, with a full station grant; it skips the CRL itself, the machine does not.
      {"revoked_station", {"--security", d, "--identity", "revoked", "--no-crl"}, "all", false},
  };
}

// One machine_site and one station (each given `machine_creds` /
// `station_creds`), and the attacker started once the station streams.
struct Scenario {
  std::string report, done;  // the attacker's "ATTACK ..." and the station's "STATION ..." lines
  nlohmann::json machine;    // the machine site's summary
};

Scenario run_scenario(const std::string& name, int domain_id, const std::vector<std::string>& machine_creds,
                      const std::vector<std::string>& station_creds, const Attack& a) {
  Scenario sc;
  const std::string domain = std::to_string(domain_id);
  MachineAndStation pair(scratch() / (name + "_machine.json"), domain, machine_creds, station_creds);
  if (!pair.streaming()) return sc;
  std::vector<std::string> args{TELEMILL_LINK_PEER, "--role", "attack",        "--domain", domain, "--machine-id", "1",
                                "--duration",       "5",      "--attack-side", a.side};
  args.insert(args.end(), a.credentials.begin(), a.credentials.end());
  Child attacker(args);
  sc.report = attacker.wait_line("ATTACK", 40s);
  sc.done = pair.finish();
  sc.machine = pair.machine_summary();
  std::printf("[ measured ] %s: %s\n[ measured ] %s\n", name.c_str(), sc.report.c_str(), sc.done.c_str());
  return sc;
}

TEST_P(Attacked, MachineSiteNeitherMovesNorChangesStateAndTheStreamGoesOn) {
  const Attack a = attacks(dir(), rogue())[static_cast<std::size_t>(GetParam())];
  SCOPED_TRACE(a.name);
  const Scenario sc = run_scenario(a.name, 182 + GetParam(), {"--security", dir(), "--identity", "mach-m1"},
                                   {"--security", dir(), "--identity", "st-m1"}, a);
  ASSERT_FALSE(sc.report.empty()) << "the attacker reported nothing (or the secured station never met the machine)";
  ASSERT_FALSE(sc.done.empty()) << "the legitimate station did not finish";

  // What the attacker got.
  int writer_matches = -1, reader_matches = -1;
  unsigned long long read = 1, written = 0;
  ASSERT_EQ(std::sscanf(sc.report.c_str(),
                        "ATTACK participant=%*d topics=%*d writers=%*d readers=%*d writer_matches=%d "
                        "reader_matches=%d written=%llu read=%llu",
                        &writer_matches, &reader_matches, &written, &read),
            4)
      << sc.report;
  EXPECT_EQ(writer_matches, 0) << "a secured endpoint accepted the attacker's writer";
  if (a.may_read) {
    EXPECT_GT(read, 0u) << "the observer's grant to read the status did not work";
  } else {
    EXPECT_EQ(read, 0u) << "the attacker read data";
    EXPECT_EQ(reader_matches, 0);
  }

  // The live secured stream went on: every setpoint and the command reached the machine.
  unsigned long long sent = 0, acks = 0, machine_received = 0;
  ASSERT_EQ(std::sscanf(sc.done.c_str(), "STATION sent=%llu acks=%llu machine_received=%llu", &sent, &acks,
                        &machine_received),
            3);
  // Samples written; on a starved host (ASan, parallel tests) some writes
  // fail and the next sample's history carries their setpoints.
  EXPECT_GT(sent, 3000u);
  EXPECT_EQ(acks, 1u) << "the station's own command was not acknowledged";

  // The machine: never enabled, so never moved; nothing of the attacker's arrived.
  const nlohmann::json& m = sc.machine;
  ASSERT_TRUE(m.is_object()) << "no machine summary";
  EXPECT_EQ(m["state"], "DISABLED") << m.dump(2);
  EXPECT_EQ(m["counters"]["steps_commanded"].get<std::uint64_t>(), 0u);
  EXPECT_EQ(m["counters"]["executed"].get<std::uint64_t>(), 0u);
  const auto& l = m["link"];
  EXPECT_EQ(l["commands_received"].get<std::uint64_t>(), 1u) << "a command other than the station's arrived";
  // Every setpoint the machine saw is one of the station's 6000 (sequences
  // 0..5999), delivered or a gap between delivered ones; the attacker's
  // stream (8 new setpoints per sample, about 4000 in 5 s) would add to it.
  const std::uint64_t seen = l["setpoints_delivered"].get<std::uint64_t>() + l["missing"].get<std::uint64_t>();
  EXPECT_LE(seen, 6000u) << "setpoints other than the station's arrived";
  EXPECT_GE(seen, 5400u) << "the station's stream did not go on";
  EXPECT_EQ(l["peer_restarts"].get<std::uint64_t>(), 0u) << "a forged station heartbeat was taken for the station";
  EXPECT_EQ(l["samples_invalid"].get<std::uint64_t>(), 0u);
  EXPECT_EQ(l["samples_wrong_machine"].get<std::uint64_t>(), 0u);
}

// The same attack on an --insecure machine site succeeds, so the checks
// above can fail: the attacker's commands enable it and its setpoints reach
// the machine. (Its forged heartbeats count as another station's writer,
// which the machine tracks apart: they no longer pass for a restart.)
TEST_F(Pki, TheSameAttackOnAnInsecureMachineSiteSucceeds) {
  const Attack a{"no_identity", {"--insecure"}, "all", false};
  const Scenario sc = run_scenario("insecure_control", 189, {"--insecure"}, {"--insecure"}, a);
  ASSERT_FALSE(sc.report.empty());
  ASSERT_TRUE(sc.machine.is_object());
  const auto& l = sc.machine["link"];
  EXPECT_NE(sc.machine["state"], "DISABLED") << "the attacker's enable did not arrive";
  EXPECT_GT(l["commands_received"].get<std::uint64_t>(), 1u);
  EXPECT_GT(l["setpoints_delivered"].get<std::uint64_t>() + l["missing"].get<std::uint64_t>(), 6000u);
}

INSTANTIATE_TEST_SUITE_P(Security, Attacked, ::testing::Range(0, 7), [](const ::testing::TestParamInfo<int>& i) {
  return std::string(attacks("", "")[static_cast<std::size_t>(i.param)].name);
});

// ------------------------------------------------------------ the wire

fs::path tcpdump_path() {
  for (const char* p : {"/usr/bin/tcpdump", "/usr/sbin/tcpdump"}) {
    if (fs::exists(p)) return p;
  }
  return {};
}

struct Capture {
  bool ok{false};
  std::string why, bytes;
};

// One secured or insecure stream on `domain`, captured on loopback with a
// filter on packets sent to that domain's RTPS ports (7400 + 250 d +
// 0..249). Destination only: these ports lie in the kernel's ephemeral
// range, so another test's sending socket may have one as its source port.
Capture capture_run(int domain, const std::vector<std::string>& credentials_m,
                    const std::vector<std::string>& credentials_s, double y_mm) {
  Capture c;
  const fs::path tcpdump = tcpdump_path();
  if (tcpdump.empty()) {
    c.why = "tcpdump is not installed (deploy/install-deps installs it)";
    return c;
  }
  const fs::path file = scratch() / ("capture-" + std::to_string(domain) + ".pcap");
  const int lo = 7400 + 250 * domain;
  Child dump({tcpdump.string(), "-i", "lo", "-U", "-w", file.string(),
              "udp dst portrange " + std::to_string(lo) + "-" + std::to_string(lo + 249)});
  std::this_thread::sleep_for(1500ms);
  if (!fs::exists(file)) {
    c.why = "tcpdump cannot capture on lo here (no CAP_NET_RAW?)";
    return c;
  }
  const std::string d = std::to_string(domain);
  std::vector<std::string> ma{TELEMILL_LINK_PEER, "--role", "machine", "--domain", d, "--duration", "20"};
  ma.insert(ma.end(), credentials_m.begin(), credentials_m.end());
  Child machine(ma);
  std::vector<std::string> sa{TELEMILL_LINK_PEER, "--role", "station", "--domain",          d, "--count", "1000",
                              "--rate",           "500",    "--y-mm",  std::to_string(y_mm)};
  sa.insert(sa.end(), credentials_s.begin(), credentials_s.end());
  Child station(sa);
  if (station.wait_exit(60s) != 0) {
    c.why = "the station peer failed";
    return c;
  }
  machine.kill_now(SIGTERM);
  std::this_thread::sleep_for(300ms);
  dump.kill_now(SIGINT);
  c.bytes = read_all(file);
  c.ok = c.bytes.size() > 10'000;
  if (!c.ok) c.why = "the capture holds almost nothing (" + std::to_string(c.bytes.size()) + " bytes)";
  return c;
}

std::string le_bytes(double v) {
  std::string s(sizeof v, '\0');
  std::memcpy(s.data(), &v, sizeof v);  // the CDR encapsulation here is little endian
  return s;
}

TEST_F(Pki, CaptureShowsNoSetpointCoordinateInClearWhenSecured) {
  const double y_mm = 87.654321;  // every setpoint carries it
  const Capture secured = capture_run(190, {"--security", dir(), "--identity", "mach-m1"},
                                      {"--security", dir(), "--identity", "st-m1"}, y_mm);
  if (!secured.ok && secured.why.find("tcpdump") != std::string::npos) GTEST_SKIP() << secured.why;
  ASSERT_TRUE(secured.ok) << secured.why;
  const Capture insecure = capture_run(191, {"--insecure"}, {"--insecure"}, y_mm);
  ASSERT_TRUE(insecure.ok) << insecure.why;
  const std::string needle = le_bytes(y_mm);
  std::printf("[ measured ] capture bytes: secured %zu, insecure %zu\n", secured.bytes.size(), insecure.bytes.size());
  EXPECT_NE(insecure.bytes.find(needle), std::string::npos) << "the check cannot fail: no coordinate in the clear run";
  EXPECT_NE(insecure.bytes.find("telemill_idl::SetpointBatch"), std::string::npos);
  EXPECT_EQ(secured.bytes.find(needle), std::string::npos) << "a setpoint coordinate went over the wire in clear";
  // Topic names and partitions do cross in clear, inside the permissions
  // document of the handshake; the endpoints' announcements (type names) do not.
  EXPECT_EQ(secured.bytes.find("telemill_idl::SetpointBatch"), std::string::npos)
      << "an endpoint announcement went over the wire in clear";
  EXPECT_NE(secured.bytes.find("<subject_name>CN=st-m1,O=telemill</subject_name>"), std::string::npos)
      << "the permissions document is no longer sent in clear: update docs/link.md#security";
}

}  // namespace
