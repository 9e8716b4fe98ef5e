// telemill-ctl: see and command machine sites from a console.
//
//   telemill-ctl --security DIR --identity NAME list [--wait 2s] [--json]
//   telemill-ctl --security DIR --identity NAME send MACHINE enable|home|hold|resume|estop|reset [--at X,Y,Z]
//
// Secured like a station: an observer identity may list, sending needs a
// station identity granted the machine. Exit codes: 0 done (send: accepted),
// 1 refused by the machine, 2 bad input or credentials, 3 no machine or no ack.

#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <iostream>

#include "args.hpp"
#include "list.hpp"
#include "print.hpp"
#include "send.hpp"
#include "telemill/link/cli.hpp"
#include "telemill/link/parse.hpp"

int main(int argc, char** argv) {
  using namespace telemill;
  CLI::App app{"telemill-ctl: list the machine sites on a DDS domain, send one of them a command"};
  app.require_subcommand(1);
  int domain = 0;
  std::string transport = "udp", qos_file, log_level = "warn";
  std::vector<std::string> peers;
  bool no_multicast = false;
  std::string bind, security_dir, identity;
  bool insecure = false;
  app.add_option("--domain", domain, "DDS domain id (0..232)")->capture_default_str();
  app.add_option("--transport", transport, "DDS transport: udp or shm")->capture_default_str();
  app.add_option("--qos", qos_file,
                 "Fast DDS XML profiles (default: FASTRTPS_DEFAULT_PROFILES_FILE or the shipped one)");
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error, off")->capture_default_str();
  link::add_discovery_flags(app, peers, no_multicast, bind);
  link::add_security_flags(app, security_dir, identity, insecure);

  auto* list = app.add_subcommand("list", "every machine site on the domain: state, owner, latency");
  list->fallthrough();
  std::string wait = "3s";
  bool json = false;
  list->add_option("--wait", wait, "how long to listen (discovery, a secured handshake, a status)")
      ->capture_default_str();
  list->add_flag("--json", json, "print JSON instead of a table");

  auto* send = app.add_subcommand("send", "send one command to one machine and print its ack");
  send->fallthrough();
  std::string machine, command, at, timeout = "10s";
  send->add_option("machine", machine, "machine id")->required();
  send->add_option("command", command, "enable, home, hold, resume, estop or reset")->required();
  send->add_option("--at", at, "home: the position the machine is at, X,Y,Z in mm, machine space");
  send->add_option("--timeout", timeout, "wait this long for the machine and then for the ack")->capture_default_str();

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // Help is not an error; every bad command line exits 2, as bad values do.
    const int rc = app.exit(e);
    return rc == 0 ? 0 : 2;
  }
  spdlog::set_level(spdlog::level::from_str(log_level));

  link::LinkOptions lo;
  ctl::ListRequest list_request;
  ctl::SendRequest send_request;
  try {
    lo.domain_id = domain;
    lo.qos_file = qos_file;
    lo.transport = link::parse_transport(transport);
    link::apply_discovery_flags(lo, peers, no_multicast, bind);
    link::apply_security_flags(lo, security_dir, identity, insecure);
    lo.validate();
    if (*list) {
      list_request.wait = link::parse_duration(wait, "--wait");
      list_request.json = json;
    } else {
      send_request = ctl::make_send_request(machine, command, at, timeout);
    }
    link::require_security_choice(lo);
  } catch (const std::exception& e) {
    std::cerr << "telemill-ctl: " << e.what() << "\n";
    return 2;
  }
  const std::string security = link::describe_security(lo);

  if (*list) {
    ctl::Listing l;
    try {
      l = ctl::list_machines(lo, list_request);
    } catch (const std::exception& e) {
      std::cerr << "telemill-ctl list: " << e.what() << "\n";
      return 2;
    }
    if (list_request.json) {
      std::cout << ctl::listing_json(l, domain, security);
    } else {
      std::string parts;
      for (const auto& p : l.partitions) parts += (parts.empty() ? "" : ", ") + p;
      std::cout << ctl::listing_table(l, "machine sites on DDS domain " + std::to_string(domain) + ", link " +
                                             security + ", partitions " + parts + ", listened " + wait + ":");
    }
    return l.machines.empty() ? 3 : 0;
  }

  ctl::SendOutcome o;
  try {
    o = ctl::send_command(lo, send_request);
  } catch (const std::exception& e) {
    std::cerr << "telemill-ctl send: " << e.what() << "\n";
    if (lo.secured()) {
      std::cerr << "telemill-ctl send: sending needs a station identity granted machine " << send_request.machine_id
                << " (deploy/telemill pki add DIR --role station --name NAME --machines " << send_request.machine_id
                << "); an observer may only list\n";
    }
    return 2;
  }
  std::cout << ctl::outcome_text(o, send_request, domain);
  return ctl::outcome_exit_code(o);
}
