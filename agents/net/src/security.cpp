#include "sprr/agents/net/security.h"

#include <openssl/bio.h>
#include <openssl/err.h>
#include <openssl/pem.h>
#include <openssl/x509.h>
#include <openssl/x509_vfy.h>

#include <filesystem>
#include <memory>

#include "sprr/agents/config/cli.h"

namespace sprr::agents {
namespace {

namespace fs = std::filesystem;

struct X509Free {
  void operator()(X509* x) const { X509_free(x); }
};
struct KeyFree {
  void operator()(EVP_PKEY* k) const { EVP_PKEY_free(k); }
};
struct StoreFree {
  void operator()(X509_STORE* s) const { X509_STORE_free(s); }
};
struct StoreCtxFree {
  void operator()(X509_STORE_CTX* c) const { X509_STORE_CTX_free(c); }
};
struct BioFree {
  void operator()(BIO* b) const { BIO_free(b); }
};
using X509Ptr = std::unique_ptr<X509, X509Free>;

std::unique_ptr<BIO, BioFree> Open(const std::string& path) {
  std::unique_ptr<BIO, BioFree> bio(BIO_new_file(path.c_str(), "r"));
  if (!bio) throw InputError("security: cannot read " + path);
  return bio;
}

X509Ptr ReadCertificate(const std::string& path) {
  auto bio = Open(path);
  X509Ptr cert(PEM_read_bio_X509(bio.get(), nullptr, nullptr, nullptr));
  if (!cert) throw InputError("security: " + path + " is not a PEM certificate");
  return cert;
}

std::string Text(const ASN1_TIME* t) {
  std::unique_ptr<BIO, BioFree> bio(BIO_new(BIO_s_mem()));
  ASN1_TIME_print(bio.get(), t);
  char* data = nullptr;
  const long n = BIO_get_mem_data(bio.get(), &data);
  return std::string(data, static_cast<std::size_t>(n));
}

std::string CommonName(X509* cert) {
  char cn[256] = {};
  if (X509_NAME_get_text_by_NID(X509_get_subject_name(cert), NID_commonName, cn, sizeof cn) < 0)
    return "";
  return cn;
}

}  // namespace

SecurityFiles SecurityFilesFor(const std::string& pki_dir, const std::string& member) {
  const fs::path dir = fs::absolute(pki_dir);
  const fs::path own = dir / "members" / member;
  SecurityFiles f;
  f.identity_ca = (dir / "identity_ca.pem").string();
  f.permissions_ca = (dir / "permissions_ca.pem").string();
  f.governance = (dir / "governance.p7s").string();
  f.certificate = (own / "cert.pem").string();
  f.private_key = (own / "key.pem").string();
  f.permissions = (own / "permissions.p7s").string();
  return f;
}

void CheckCredentials(const SecurityFiles& files, const std::string& member) {
  for (const std::string* path : {&files.identity_ca, &files.permissions_ca, &files.governance,
                                  &files.certificate, &files.private_key, &files.permissions}) {
    if (!fs::is_regular_file(*path))
      throw InputError("security: " + *path +
                       " is missing (make a PKI with "
                       "deploy/security/make-pki.sh, or copy " +
                       member + "'s files there)");
  }
  const X509Ptr cert = ReadCertificate(files.certificate);
  if (X509_cmp_current_time(X509_get0_notAfter(cert.get())) < 0)
    throw InputError("security: certificate " + files.certificate + " expired on " +
                     Text(X509_get0_notAfter(cert.get())));
  if (X509_cmp_current_time(X509_get0_notBefore(cert.get())) > 0)
    throw InputError("security: certificate " + files.certificate + " is not valid before " +
                     Text(X509_get0_notBefore(cert.get())));
  const X509Ptr ca = ReadCertificate(files.identity_ca);
  std::unique_ptr<X509_STORE, StoreFree> store(X509_STORE_new());
  std::unique_ptr<X509_STORE_CTX, StoreCtxFree> ctx(X509_STORE_CTX_new());
  if (!store || !ctx || X509_STORE_add_cert(store.get(), ca.get()) != 1 ||
      X509_STORE_CTX_init(ctx.get(), store.get(), cert.get(), nullptr) != 1)
    throw InputError("security: cannot set up the check of " + files.certificate);
  if (X509_verify_cert(ctx.get()) != 1)
    throw InputError("security: certificate " + files.certificate +
                     " was not issued by the identity CA " + files.identity_ca + " (" +
                     X509_verify_cert_error_string(X509_STORE_CTX_get_error(ctx.get())) + ")");
  const std::string cn = CommonName(cert.get());
  if (cn != member)
    throw InputError("security: certificate " + files.certificate + " belongs to " +
                     (cn.empty() ? std::string("nobody (no CN)") : cn) + ", not to " + member);
  auto bio = Open(files.private_key);
  std::unique_ptr<EVP_PKEY, KeyFree> key(
      PEM_read_bio_PrivateKey(bio.get(), nullptr, nullptr, nullptr));
  if (!key) throw InputError("security: " + files.private_key + " is not a PEM private key");
  if (X509_check_private_key(cert.get(), key.get()) != 1) {
    ERR_clear_error();
    throw InputError("security: " + files.private_key + " is not the key of " + files.certificate);
  }
}

}  // namespace sprr::agents
