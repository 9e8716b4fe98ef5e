#pragma once
// What telemill-ctl prints: the listing as a table or JSON, and a command's
// outcome. Text only; no DDS.

#include <string>

#include "list.hpp"
#include "send.hpp"

namespace telemill::ctl {

// "free", "this tool" or the controller id in hex.
std::string owner_text(std::uint64_t controller_id, std::uint64_t own_controller_id);

// `header`: the domain and the security mode, said on the first line.
std::string listing_table(const Listing& l, const std::string& header);
std::string listing_json(const Listing& l, int domain_id, const std::string& security);

// The lines `send` prints, and its exit code: 0 accepted, 1 refused, 3 no
// machine or no ack.
std::string outcome_text(const SendOutcome& o, const SendRequest& r, int domain_id);
int outcome_exit_code(const SendOutcome& o);

}  // namespace telemill::ctl
