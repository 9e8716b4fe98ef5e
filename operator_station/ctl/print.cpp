#include "print.hpp"

#include <cinttypes>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <sstream>

namespace telemill::ctl {

namespace {

constexpr const char* kRttMeaning =
    "the machine's heartbeat round trip to its stations: median of its newest 16 echoes, on the machine's own "
    "clock ('-': no station connected)";
constexpr const char* kAgeMeaning = "since the machine's newest status reached this tool, on this host's clock";

template <typename... A>
std::string format(const char* f, A... a) {
  char buf[512];
  std::snprintf(buf, sizeof buf, f, a...);
  return buf;
}

std::string reason_text(Reason r) {
  return r == Reason::none ? std::string("-") : std::string(to_string(r));
}

std::string point_text(const MachinePoint& p) {
  return format("%.3f,%.3f,%.3f", p.x(), p.y(), p.z());
}

double age_ms(const Listing& l, const link::FleetMachine& m) {
  return static_cast<double>(l.listed_at_ns - m.received_ns) * 1e-6;
}

}  // namespace

std::string owner_text(std::uint64_t controller_id, std::uint64_t own_controller_id) {
  if (controller_id == 0) return "free";
  if (controller_id == own_controller_id) return "this tool";
  return format("0x%016" PRIx64, controller_id);
}

std::string listing_table(const Listing& l, const std::string& header) {
  std::ostringstream os;
  os << header << "\n";
  if (l.machines.empty()) {
    os << "no machine site answered\n";
    return os.str();
  }
  os << format("%-4s %-10s %-28s %-18s %-20s %-7s %-24s %7s %7s\n", "ID", "STATE", "REASON", "OWNER", "SESSION",
               "AT_REST", "PATH_mm", "RTT_ms", "AGE_ms");
  for (const auto& m : l.machines) {
    const MachineStatus& s = m.status;
    const std::string rtt = s.link_round_trip_ms > 0.0 ? format("%.2f", s.link_round_trip_ms) : std::string("-");
    os << format("%-4" PRIu32 " %-10s %-28s %-18s %-20" PRIu64 " %-7s %-24s %7s %7.0f\n", s.machine_id,
                 std::string(to_string(s.state)).c_str(), reason_text(s.reason).c_str(),
                 owner_text(s.controller_id, l.own_controller_id).c_str(), s.session_id, s.at_rest ? "yes" : "no",
                 point_text(s.path_p_M).c_str(), rtt.c_str(), age_ms(l, m));
  }
  os << "RTT: " << kRttMeaning << "\nAGE: " << kAgeMeaning << "\n";
  if (l.refused > 0) os << l.refused << " status samples refused (malformed, or another partition's machine id)\n";
  return os.str();
}

std::string listing_json(const Listing& l, int domain_id, const std::string& security) {
  nlohmann::json j;
  j["domain"] = domain_id;
  j["security"] = security;
  j["partitions"] = l.partitions;
  j["refused"] = l.refused;
  j["rtt_ms_is"] = kRttMeaning;
  j["age_ms_is"] = kAgeMeaning;
  j["machines"] = nlohmann::json::array();
  for (const auto& m : l.machines) {
    const MachineStatus& s = m.status;
    j["machines"].push_back({
        {"machine_id", s.machine_id},
        {"state", std::string(to_string(s.state))},
        {"reason", s.reason == Reason::none ? std::string() : std::string(to_string(s.reason))},
        {"controller_id", s.controller_id},
        {"owner", owner_text(s.controller_id, l.own_controller_id)},
        {"session_id", s.session_id},
        {"at_rest", s.at_rest},
        {"path_p_M", {s.path_p_M.x(), s.path_p_M.y(), s.path_p_M.z()}},
        {"rtt_ms", s.link_round_trip_ms > 0.0 ? nlohmann::json(s.link_round_trip_ms) : nlohmann::json(nullptr)},
        {"age_ms", age_ms(l, m)},
        {"statuses", m.statuses},
    });
  }
  return j.dump(2) + "\n";
}

std::string outcome_text(const SendOutcome& o, const SendRequest& r, int domain_id) {
  std::ostringstream os;
  const std::string who = "machine " + std::to_string(r.machine_id);
  const auto state_after = [&] {
    return o.after ? std::string(to_string(o.after->state)) : std::string(to_string(o.ack.state_after));
  };
  switch (o.kind) {
    case SendOutcome::Kind::no_machine:
      os << "no machine site " << r.machine_id << " answered on DDS domain " << domain_id << " within "
         << format("%.1f", o.waited_s) << " s (is it running with --machine-id " << r.machine_id
         << " on this domain, secured alike? telemill-ctl list shows what answers)\n";
      break;
    case SendOutcome::Kind::no_ack:
      os << who << ": no ack for " << r.name << " within " << format("%.1f", o.waited_s) << " s"
         << (o.after ? "; last reported state " + std::string(to_string(o.after->state)) : std::string()) << "\n";
      break;
    case SendOutcome::Kind::accepted:
      os << who << ": " << r.name << " accepted; state " << state_after() << " (ack after "
         << format("%.1f", o.ack_round_trip_ms) << " ms)\n";
      if (o.released_control) {
        os << who << ": this tool controlled the free machine for the command and handed control back\n";
      }
      break;
    case SendOutcome::Kind::refused: {
      os << who << ": " << r.name << " REFUSED: " << to_string(o.ack.reason) << "; state " << state_after()
         << " (ack after " << format("%.1f", o.ack_round_trip_ms) << " ms)\n";
      if (o.ack.reason == Reason::foreign_writer) {
        const std::uint64_t owner = o.after ? o.after->controller_id : o.before ? o.before->controller_id : 0;
        os << who << " is controlled by participant " << owner_text(owner, o.own_controller_id)
           << "; only its controller may enable, home, resume or reset it (hold and estop are obeyed from anyone). "
           << "To take over: stop the controlling station (the machine frees itself when that station's link is "
           << "lost), or start a station with operator_station --take-control\n";
      }
      break;
    }
  }
  return os.str();
}

int outcome_exit_code(const SendOutcome& o) {
  switch (o.kind) {
    case SendOutcome::Kind::accepted: return 0;
    case SendOutcome::Kind::refused: return 1;
    case SendOutcome::Kind::no_machine:
    case SendOutcome::Kind::no_ack: return 3;
  }
  return 3;
}

}  // namespace telemill::ctl
