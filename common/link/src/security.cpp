#include "telemill/link/security.hpp"

#include <fnmatch.h>
#include <openssl/bio.h>
#include <openssl/err.h>
#include <openssl/pem.h>
#include <openssl/pkcs7.h>
#include <openssl/x509.h>
#include <openssl/x509_vfy.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string_view>

namespace telemill::link {

namespace fs = std::filesystem;

bool SecurityOptions::requested() const noexcept {
  return !dir.empty() || !identity.empty() || !identity_ca.empty() || !certificate.empty() || !private_key.empty() ||
         !crl.empty() || !permissions_ca.empty() || !governance.empty() || !permissions.empty();
}

namespace {

// ---- OpenSSL owners ----
struct BioFree {
  void operator()(BIO* b) const noexcept { BIO_free_all(b); }
};
struct X509Free {
  void operator()(X509* x) const noexcept { X509_free(x); }
};
struct CrlFree {
  void operator()(X509_CRL* x) const noexcept { X509_CRL_free(x); }
};
struct KeyFree {
  void operator()(EVP_PKEY* k) const noexcept { EVP_PKEY_free(k); }
};
struct StoreFree {
  void operator()(X509_STORE* s) const noexcept { X509_STORE_free(s); }
};
struct StoreCtxFree {
  void operator()(X509_STORE_CTX* s) const noexcept { X509_STORE_CTX_free(s); }
};
struct Pkcs7Free {
  void operator()(PKCS7* p) const noexcept { PKCS7_free(p); }
};
using Bio = std::unique_ptr<BIO, BioFree>;
using Cert = std::unique_ptr<X509, X509Free>;
using Crl = std::unique_ptr<X509_CRL, CrlFree>;
using Key = std::unique_ptr<EVP_PKEY, KeyFree>;
using Store = std::unique_ptr<X509_STORE, StoreFree>;
using StoreCtx = std::unique_ptr<X509_STORE_CTX, StoreCtxFree>;
using Pkcs7 = std::unique_ptr<PKCS7, Pkcs7Free>;

[[noreturn]] void fail(const std::string& file, const std::string& what) {
  ERR_clear_error();
  throw std::runtime_error("link security: " + file + ": " + what);
}

Bio open_file(const std::string& file) {
  Bio b(BIO_new_file(file.c_str(), "r"));
  if (!b) fail(file, "cannot be read");
  return b;
}

Cert read_cert(const std::string& file) {
  Bio b = open_file(file);
  Cert c(PEM_read_bio_X509(b.get(), nullptr, nullptr, nullptr));
  if (!c) fail(file, "not a PEM certificate");
  return c;
}

std::string absolute(const std::string& p) {
  return fs::absolute(fs::path(p)).lexically_normal().string();
}

void check_readable(const std::string& file, const char* what) {
  if (!fs::is_regular_file(file)) fail(file, std::string("the ") + what + " does not exist");
  if (::access(file.c_str(), R_OK) != 0) fail(file, std::string("the ") + what + " is not readable");
}

// Both CAs' certificates must be valid now too: an expired CA fails every
// handshake.
void check_dates(const std::string& file, const X509* c, const char* what) {
  if (X509_cmp_current_time(X509_get0_notBefore(c)) > 0) fail(file, std::string("the ") + what + " is not valid yet");
  if (X509_cmp_current_time(X509_get0_notAfter(c)) < 0) fail(file, std::string("the ") + what + " has expired");
}

Store store_of(const std::string& ca_file) {
  Store s(X509_STORE_new());
  if (!s || X509_STORE_load_file(s.get(), ca_file.c_str()) != 1) fail(ca_file, "holds no PEM CA certificate");
  return s;
}

// The signed XML inside an S/MIME document, verified against the CA.
std::string verified_content(const std::string& file, const std::string& ca_file, const char* what) {
  Bio in = open_file(file);
  BIO* content_raw = nullptr;
  Pkcs7 p7(SMIME_read_PKCS7(in.get(), &content_raw));
  Bio content(content_raw);
  if (!p7) fail(file, std::string("the ") + what + " is not an S/MIME signed document (sign it: deploy/telemill pki)");
  // The default purpose check (S/MIME signing) is the plugin's too: a CA
  // without digitalSignature in its key usage is refused by both.
  Store store = store_of(ca_file);
  Bio out(BIO_new(BIO_s_mem()));
  if (PKCS7_verify(p7.get(), nullptr, store.get(), content.get(), out.get(), PKCS7_TEXT) != 1) {
    const unsigned long e = ERR_peek_last_error();
    const std::string why = e != 0 ? ERR_reason_error_string(e) : "unknown";
    fail(file, std::string("bad signature: the ") + what + " is not signed by the permissions CA " + ca_file + " (" +
                   why + ")");
  }
  char* data = nullptr;
  const long n = BIO_get_mem_data(out.get(), &data);
  return std::string(data, static_cast<std::size_t>(n));
}

// ---- a little XML reading: the documents are the small fixed shapes of the
// DDS Security specification, so plain searches suffice for the checks.
std::vector<std::string_view> elements(std::string_view xml, std::string_view tag) {
  std::vector<std::string_view> out;
  std::string open(1, '<'), close("</");
  open.append(tag).push_back('>');
  close.append(tag).push_back('>');
  for (std::size_t pos = xml.find(open); pos != std::string_view::npos; pos = xml.find(open, pos)) {
    const std::size_t start = pos + open.size();
    const std::size_t end = xml.find(close, start);
    if (end == std::string_view::npos) break;
    out.push_back(xml.substr(start, end - start));
    pos = end + close.size();
  }
  return out;
}

std::string trim(std::string_view s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string_view::npos) return {};
  return std::string(s.substr(b, s.find_last_not_of(" \t\r\n") - b + 1));
}

// <grant> elements carry a name attribute; find each by its opening tag.
std::vector<std::string_view> grants(std::string_view xml) {
  std::vector<std::string_view> out;
  for (std::size_t pos = xml.find("<grant"); pos != std::string_view::npos; pos = xml.find("<grant", pos)) {
    const std::size_t end = xml.find("</grant>", pos);
    if (end == std::string_view::npos) break;
    out.push_back(xml.substr(pos, end - pos));
    pos = end;
  }
  return out;
}

bool domain_allowed(std::string_view block, int domain) {
  for (auto d : elements(block, "domains")) {
    for (auto id : elements(d, "id")) {
      if (trim(id) == std::to_string(domain)) return true;
    }
    for (auto r : elements(d, "id_range")) {
      const auto lo = elements(r, "min"), hi = elements(r, "max");
      // An unreadable bound matches nothing (the plugin would refuse the file).
      const long l = lo.empty() ? 0 : std::strtol(trim(lo[0]).c_str(), nullptr, 10);
      const long h = hi.empty() ? 232 : std::strtol(trim(hi[0]).c_str(), nullptr, 10);
      if (domain >= l && domain <= h) return true;
    }
  }
  return false;
}

// "2026-01-01T00:00:00" (UTC) to time_t.
std::time_t utc_time(const std::string& s, const std::string& file) {
  std::tm tm{};
  if (strptime(s.c_str(), "%Y-%m-%dT%H:%M:%S", &tm) == nullptr) fail(file, "unreadable validity time '" + s + "'");
  return timegm(&tm);
}

}  // namespace

std::string certificate_subject(const std::string& certificate_file) {
  const Cert c = read_cert(certificate_file);
  Bio out(BIO_new(BIO_s_mem()));
  X509_NAME_print_ex(out.get(), X509_get_subject_name(c.get()), 0, XN_FLAG_RFC2253);
  char* data = nullptr;
  const long n = BIO_get_mem_data(out.get(), &data);
  return std::string(data, static_cast<std::size_t>(n));
}

SecurityFiles resolve_security_files(const SecurityOptions& o) {
  if (!o.dir.empty() && o.identity.empty()) {
    throw std::invalid_argument("link security: a credentials directory (--security " + o.dir +
                                ") needs the identity to use (--identity NAME, one of " + o.dir + "/identities/*)");
  }
  const fs::path dir(o.dir);
  const fs::path id = dir / "identities" / o.identity;
  auto pick = [&](const std::string& given, const fs::path& in_dir, const char* what) {
    if (!given.empty()) return absolute(given);
    if (o.dir.empty()) throw std::invalid_argument(std::string("link security: the ") + what + " file is not given");
    return absolute(in_dir.string());
  };
  SecurityFiles f;
  f.identity_ca = pick(o.identity_ca, dir / "identity_ca.pem", "identity CA");
  f.certificate = pick(o.certificate, id / "cert.pem", "identity certificate");
  f.private_key = pick(o.private_key, id / "key.pem", "private key");
  f.permissions_ca = pick(o.permissions_ca, dir / "permissions_ca.pem", "permissions CA");
  f.governance = pick(o.governance, dir / "governance.smime", "governance");
  f.permissions = pick(o.permissions, id / "permissions.smime", "permissions");
  if (!o.crl.empty()) {
    f.crl = absolute(o.crl);
  } else if (!o.dir.empty()) {
    f.crl = absolute((dir / "crl.pem").string());
  }
  return f;
}

namespace {

// The <grant> of the permissions document `perm` that names the certificate's subject.
std::string_view grant_of(const SecurityFiles& f, const std::string& perm) {
  const std::string subject = certificate_subject(f.certificate);
  std::string_view grant;
  std::vector<std::string> subjects;
  for (auto g : grants(perm)) {
    for (auto s : elements(g, "subject_name")) {
      subjects.push_back(trim(s));
      if (trim(s) == subject) grant = g;
    }
  }
  if (grant.empty()) {
    std::string seen;
    for (const auto& s : subjects) seen += (seen.empty() ? "'" : ", '") + s + "'";
    fail(f.permissions, "subject mismatch: no grant for the certificate's subject '" + subject +
                            "' (RFC 2253 order); the grants name " + (seen.empty() ? "no subject" : seen));
  }
  return grant;
}

}  // namespace

void check_security_files(const SecurityFiles& f, int domain_id, const std::vector<std::string>& partitions) {
  check_readable(f.identity_ca, "identity CA certificate");
  check_readable(f.certificate, "identity certificate");
  check_readable(f.private_key, "private key");
  if (!f.crl.empty()) check_readable(f.crl, "certificate revocation list");
  check_readable(f.permissions_ca, "permissions CA certificate");
  check_readable(f.governance, "governance document");
  check_readable(f.permissions, "permissions document");

  // The identity: dates, issuer, revocation, key.
  const Cert ca = read_cert(f.identity_ca);
  check_dates(f.identity_ca, ca.get(), "identity CA certificate");
  const Cert cert = read_cert(f.certificate);
  check_dates(f.certificate, cert.get(), "identity certificate");
  {
    Store store = store_of(f.identity_ca);
    if (!f.crl.empty()) {
      Bio b = open_file(f.crl);
      Crl crl(PEM_read_bio_X509_CRL(b.get(), nullptr, nullptr, nullptr));
      if (!crl) fail(f.crl, "not a PEM certificate revocation list");
      if (X509_cmp_current_time(X509_CRL_get0_nextUpdate(crl.get())) < 0) {
        fail(f.crl, "the revocation list has expired (renew it: deploy/telemill pki revoke, or pki init anew)");
      }
      X509_STORE_add_crl(store.get(), crl.get());
      X509_STORE_set_flags(store.get(), X509_V_FLAG_CRL_CHECK);
    }
    StoreCtx ctx(X509_STORE_CTX_new());
    X509_STORE_CTX_init(ctx.get(), store.get(), cert.get(), nullptr);
    if (X509_verify_cert(ctx.get()) != 1) {
      const int e = X509_STORE_CTX_get_error(ctx.get());
      if (e == X509_V_ERR_CERT_REVOKED) fail(f.certificate, "this identity is revoked (listed in " + f.crl + ")");
      fail(f.certificate,
           std::string("not accepted by the identity CA ") + f.identity_ca + ": " + X509_verify_cert_error_string(e));
    }
  }
  {
    Bio b = open_file(f.private_key);
    Key key(PEM_read_bio_PrivateKey(b.get(), nullptr, nullptr, nullptr));
    if (!key) fail(f.private_key, "not a PEM private key (or an encrypted one)");
    if (X509_check_private_key(cert.get(), key.get()) != 1) {
      fail(f.private_key, "this key does not belong to the certificate " + f.certificate);
    }
  }

  // Governance and permissions: signatures, then what they grant.
  const Cert pca = read_cert(f.permissions_ca);
  check_dates(f.permissions_ca, pca.get(), "permissions CA certificate");
  if (X509_cmp(pca.get(), ca.get()) == 0) {
    fail(f.permissions_ca,
         "the permissions CA is the identity CA: any identity could then sign its own permissions; use two CAs");
  }
  const std::string gov = verified_content(f.governance, f.permissions_ca, "governance");
  if (!domain_allowed(gov, domain_id)) {
    fail(f.governance, "no domain rule covers domain " + std::to_string(domain_id));
  }
  const std::string perm = verified_content(f.permissions, f.permissions_ca, "permissions");
  const std::string_view grant = grant_of(f, perm);
  const std::time_t now = std::time(nullptr);
  for (auto v : elements(grant, "validity")) {
    const auto nb = elements(v, "not_before"), na = elements(v, "not_after");
    if (!nb.empty() && now < utc_time(trim(nb[0]), f.permissions)) fail(f.permissions, "the grant is not valid yet");
    if (!na.empty() && now > utc_time(trim(na[0]), f.permissions)) fail(f.permissions, "the grant has expired");
  }
  bool domain_ok = false;
  for (auto rule : elements(grant, "allow_rule")) domain_ok = domain_ok || domain_allowed(rule, domain_id);
  if (!domain_ok) fail(f.permissions, "missing grant: no allow rule for domain " + std::to_string(domain_id));
  for (const auto& partition : partitions) {
    bool partition_ok = false;
    for (auto rule : elements(grant, "allow_rule")) {
      if (!domain_allowed(rule, domain_id)) continue;
      for (auto p : elements(rule, "partition")) {
        if (fnmatch(trim(p).c_str(), partition.c_str(), 0) == 0) partition_ok = true;
      }
    }
    if (!partition_ok) {
      const std::string id = partition.rfind("telemill/m", 0) == 0 ? partition.substr(10) : std::string();
      fail(f.permissions, "missing grant for this partition: no allow rule names " + partition +
                              (id.empty() ? std::string() : " (machine id " + id + ")"));
    }
  }
}

void check_security_files(const SecurityFiles& f, int domain_id, std::uint32_t machine_id) {
  check_security_files(f, domain_id, std::vector<std::string>{"telemill/m" + std::to_string(machine_id)});
}

std::vector<std::string> granted_subscribe_partitions(const SecurityFiles& f, int domain_id) {
  const std::string perm = verified_content(f.permissions, f.permissions_ca, "permissions");
  const std::string_view grant = grant_of(f, perm);
  std::vector<std::string> out;
  for (auto rule : elements(grant, "allow_rule")) {
    if (!domain_allowed(rule, domain_id)) continue;
    for (auto sub : elements(rule, "subscribe")) {
      for (auto p : elements(sub, "partition")) {
        std::string name = trim(p);
        if (std::find(out.begin(), out.end(), name) == out.end()) out.push_back(std::move(name));
      }
    }
  }
  return out;
}

std::vector<std::pair<std::string, std::string>> security_properties(const SecurityFiles& f) {
  const std::string auth = "dds.sec.auth.builtin.PKI-DH.";
  const std::string access = "dds.sec.access.builtin.Access-Permissions.";
  std::vector<std::pair<std::string, std::string>> p = {
      {"dds.sec.auth.plugin", "builtin.PKI-DH"},
      {auth + "identity_ca", "file://" + f.identity_ca},
      {auth + "identity_certificate", "file://" + f.certificate},
      {auth + "private_key", "file://" + f.private_key},
      {"dds.sec.access.plugin", "builtin.Access-Permissions"},
      {access + "permissions_ca", "file://" + f.permissions_ca},
      {access + "governance", "file://" + f.governance},
      {access + "permissions", "file://" + f.permissions},
      {"dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC"},
  };
  if (!f.crl.empty()) p.emplace_back(auth + "identity_crl", "file://" + f.crl);
  return p;
}

std::string secured_creation_hint(const SecurityFiles& f) {
  return "the security plugins refused the credentials of " + f.certificate + "; likely reasons: a bad signature on " +
         f.governance + " or " + f.permissions + " (not S/MIME -text signed by " + f.permissions_ca +
         "), a subject mismatch between the certificate and " +
         "the permissions, an expired certificate or grant, a governance or permissions document Fast DDS cannot " +
         "parse, or a missing grant for this domain or partition (remake it: deploy/telemill pki add)";
}

}  // namespace telemill::link
