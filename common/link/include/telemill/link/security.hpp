#pragma once
// DDS Security for the link: the builtin PKI-DH authentication,
// Access-Permissions access control and AES-GCM-GMAC crypto plugins of
// Fast DDS 2.9.1. Credentials come from `deploy/telemill pki` (see
// docs/link.md#security).
//
// Fast DDS reports any set-up failure only as "Cannot create participant";
// check_security_files() therefore checks, before the participant exists,
// everything that can be checked cheaply here and names what is wrong.

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace telemill::link {

struct SecurityOptions {
  // A directory made by `deploy/telemill pki init` and the name of an
  // identity added to it (`pki add DIR --name NAME`): the files below are
  // taken from DIR/identities/NAME and DIR.
  std::string dir;
  std::string identity;
  // Each one given here overrides the one found in `dir`.
  std::string identity_ca;     // PEM, the identity CA (several certificates allowed)
  std::string certificate;     // PEM, this participant's identity certificate
  std::string private_key;     // PEM, its key
  std::string crl;             // PEM, revoked identities (optional when not in `dir`)
  std::string permissions_ca;  // PEM, the CA that signs governance and permissions
  std::string governance;      // S/MIME signed governance XML
  std::string permissions;     // S/MIME signed permissions XML of this identity

  // True when any setting is given: the link then runs secured.
  bool requested() const noexcept;
};

// The files a secured participant loads, all absolute paths.
struct SecurityFiles {
  std::string identity_ca, certificate, private_key, crl, permissions_ca, governance, permissions;
};

// Fills in the paths from the options (throws std::invalid_argument naming the
// missing setting).
SecurityFiles resolve_security_files(const SecurityOptions& o);

// Throws std::runtime_error naming the file and the problem: a missing or
// unreadable file, a certificate not valid now, not issued by the identity CA
// or revoked, a key that does not belong to the certificate, a governance or
// permissions document not signed by the permissions CA, a permissions subject
// other than the certificate's (RFC 2253), permissions not valid now, or no
// grant for the partition telemill/m<machine_id> or the domain.
void check_security_files(const SecurityFiles& f, int domain_id, std::uint32_t machine_id);
// The same for an endpoint that spans machines: every one of `partitions`
// must be granted.
void check_security_files(const SecurityFiles& f, int domain_id, const std::vector<std::string>& partitions);

// The partitions the grant of this identity lets it subscribe to on the
// domain, as the permissions document names them (patterns included), in
// document order without repeats. Throws like check_security_files when the
// document is not signed by the permissions CA or has no grant for the
// certificate's subject.
std::vector<std::string> granted_subscribe_partitions(const SecurityFiles& f, int domain_id);

// The participant properties that switch the three builtin plugins on.
std::vector<std::pair<std::string, std::string>> security_properties(const SecurityFiles& f);

// Said when creating a secured participant fails although the checks passed.
std::string secured_creation_hint(const SecurityFiles& f);

// The certificate's subject in RFC 2253 order (what <subject_name> must say).
std::string certificate_subject(const std::string& certificate_file);

}  // namespace telemill::link
