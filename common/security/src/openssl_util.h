#pragma once
// Thin RAII over the OpenSSL calls the PKI needs (private to semvs_security).
#include <openssl/evp.h>
#include <openssl/pkcs7.h>
#include <openssl/x509.h>

#include <memory>
#include <string>

namespace semvs::security::ossl {

struct Free {
  void operator()(X509* p) const { X509_free(p); }
  void operator()(EVP_PKEY* p) const { EVP_PKEY_free(p); }
  void operator()(BIO* p) const { BIO_free_all(p); }
  void operator()(X509_STORE* p) const { X509_STORE_free(p); }
  void operator()(X509_STORE_CTX* p) const { X509_STORE_CTX_free(p); }
  void operator()(PKCS7* p) const { PKCS7_free(p); }
};
template <typename T>
using Ptr = std::unique_ptr<T, Free>;

// The last OpenSSL error as text (and clears the queue).
std::string LastError();

Ptr<EVP_PKEY> NewP256Key();
// A certificate for "CN=<cn>", signed by issuer/issuer_key (self-signed when
// issuer is null, then issuer_key must be `key`). Validity in seconds from now.
Ptr<X509> IssueCertificate(const std::string& cn, EVP_PKEY* key, X509* issuer, EVP_PKEY* issuer_key,
                           long not_before_s, long not_after_s, bool ca);

// Loading throws SecurityError naming the file.
Ptr<X509> LoadCertificate(const std::string& path);
Ptr<EVP_PKEY> LoadPrivateKey(const std::string& path);
void WriteCertificate(const std::string& path, X509* cert);
void WritePrivateKey(const std::string& path, EVP_PKEY* key);  // mode 0600

// S/MIME (detached, text) signature of `text` by cert/key, as `openssl smime
// -sign -text` writes it and Fast DDS reads it.
std::string SignSmime(const std::string& text, X509* cert, EVP_PKEY* key);
// Verifies an S/MIME file against `ca`; returns false with `why`, else the content.
bool VerifySmime(const std::string& path, X509* ca, std::string* content, std::string* why);

// Verifies `cert` against the single trusted `ca`: 0 when valid, else an X509_V_ERR_* code.
int VerifyAgainst(X509* cert, X509* ca);

// The reason VerifyAgainst gave `err`, naming the files: expired (with the
// date), not yet valid, or foreign (not issued by the CA at ca_path).
std::string CertificateError(int err, const std::string& cert_path, X509* cert, const std::string& ca_path);

std::string SubjectOf(X509* cert);  // RFC 2253, e.g. "CN=semvs-stage"
std::string IssuerOf(X509* cert);
std::string NotBefore(X509* cert);  // UTC, YYYY-MM-DDTHH:MM:SS
std::string NotAfter(X509* cert);
double DaysLeft(X509* cert);        // until notAfter (negative when expired)

}  // namespace semvs::security::ossl
