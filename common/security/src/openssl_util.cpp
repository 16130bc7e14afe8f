#include "openssl_util.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <openssl/bn.h>
#include <openssl/err.h>
#include <openssl/pem.h>
#include <openssl/x509v3.h>

#include <cstdio>
#include <ctime>

#include "semvs/security/pki.h"

namespace semvs::security::ossl {
namespace {

std::string BioText(BIO* bio) {
  char* data = nullptr;
  const long n = BIO_get_mem_data(bio, &data);
  return n > 0 ? std::string(data, static_cast<size_t>(n)) : std::string();
}

void AddExtension(X509* cert, X509* issuer, int nid, const char* value) {
  X509V3_CTX ctx;
  X509V3_set_ctx_nodb(&ctx);
  X509V3_set_ctx(&ctx, issuer ? issuer : cert, cert, nullptr, nullptr, 0);
  X509_EXTENSION* ext = X509V3_EXT_conf_nid(nullptr, &ctx, nid, value);
  if (!ext || !X509_add_ext(cert, ext, -1)) {
    X509_EXTENSION_free(ext);
    throw SecurityError("cannot add certificate extension " + std::string(value) + ": " + LastError());
  }
  X509_EXTENSION_free(ext);
}

std::string TimeText(const ASN1_TIME* t) {
  struct tm tm {};
  if (ASN1_TIME_to_tm(t, &tm) != 1) return "?";
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
  return buf;
}

Ptr<BIO> OpenRead(const std::string& path, const char* what) {
  Ptr<BIO> in(BIO_new_file(path.c_str(), "r"));
  if (!in) throw SecurityError(std::string(what) + " " + path + " cannot be read (missing?)");
  return in;
}

}  // namespace

std::string LastError() {
  const unsigned long e = ERR_get_error();
  ERR_clear_error();
  if (e == 0) return "unknown OpenSSL error";
  char buf[256];
  ERR_error_string_n(e, buf, sizeof buf);
  return buf;
}

Ptr<EVP_PKEY> NewP256Key() {
  Ptr<EVP_PKEY> key(EVP_EC_gen("P-256"));
  if (!key) throw SecurityError("cannot generate an ECDSA P-256 key: " + LastError());
  return key;
}

Ptr<X509> IssueCertificate(const std::string& cn, EVP_PKEY* key, X509* issuer, EVP_PKEY* issuer_key,
                           long not_before_s, long not_after_s, bool ca) {
  Ptr<X509> x(X509_new());
  X509_set_version(x.get(), 2);
  BIGNUM* bn = BN_new();
  BN_rand(bn, 63, BN_RAND_TOP_ANY, BN_RAND_BOTTOM_ANY);
  BN_to_ASN1_INTEGER(bn, X509_get_serialNumber(x.get()));
  BN_free(bn);
  X509_gmtime_adj(X509_getm_notBefore(x.get()), not_before_s);
  X509_gmtime_adj(X509_getm_notAfter(x.get()), not_after_s);
  X509_NAME* name = X509_get_subject_name(x.get());
  X509_NAME_add_entry_by_txt(name, "CN", MBSTRING_ASC, reinterpret_cast<const unsigned char*>(cn.c_str()), -1, -1, 0);
  X509_set_issuer_name(x.get(), issuer ? X509_get_subject_name(issuer) : name);
  X509_set_pubkey(x.get(), key);
  AddExtension(x.get(), issuer, NID_basic_constraints, ca ? "critical,CA:TRUE" : "critical,CA:FALSE");
  // A CA also signs S/MIME documents (the permissions CA): digitalSignature too.
  AddExtension(x.get(), issuer, NID_key_usage,
               ca ? "critical,digitalSignature,keyCertSign,cRLSign" : "critical,digitalSignature,keyAgreement");
  AddExtension(x.get(), issuer, NID_subject_key_identifier, "hash");
  if (X509_sign(x.get(), issuer_key, EVP_sha256()) == 0)
    throw SecurityError("cannot sign the certificate of " + cn + ": " + LastError());
  return x;
}

Ptr<X509> LoadCertificate(const std::string& path) {
  auto in = OpenRead(path, "certificate");
  Ptr<X509> x(PEM_read_bio_X509(in.get(), nullptr, nullptr, nullptr));
  if (!x) throw SecurityError("certificate " + path + " is not a PEM X.509 certificate: " + LastError());
  return x;
}

Ptr<EVP_PKEY> LoadPrivateKey(const std::string& path) {
  auto in = OpenRead(path, "private key");
  Ptr<EVP_PKEY> k(PEM_read_bio_PrivateKey(in.get(), nullptr, nullptr, nullptr));
  if (!k) throw SecurityError("private key " + path + " is not an unencrypted PEM key: " + LastError());
  return k;
}

void WriteCertificate(const std::string& path, X509* cert) {
  Ptr<BIO> out(BIO_new_file(path.c_str(), "w"));
  if (!out || !PEM_write_bio_X509(out.get(), cert)) throw SecurityError("cannot write " + path + ": " + LastError());
}

void WritePrivateKey(const std::string& path, EVP_PKEY* key) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
  if (fd < 0) throw SecurityError("cannot create " + path);
  ::fchmod(fd, 0600);  // also when the file existed with wider permissions
  FILE* f = ::fdopen(fd, "w");
  Ptr<BIO> out(BIO_new_fp(f, BIO_CLOSE));
  if (!out || !PEM_write_bio_PrivateKey(out.get(), key, nullptr, nullptr, 0, nullptr, nullptr))
    throw SecurityError("cannot write " + path + ": " + LastError());
}

std::string SignSmime(const std::string& text, X509* cert, EVP_PKEY* key) {
  Ptr<BIO> in(BIO_new_mem_buf(text.data(), static_cast<int>(text.size())));
  const int flags = PKCS7_DETACHED | PKCS7_TEXT | PKCS7_STREAM;
  Ptr<PKCS7> p7(PKCS7_sign(cert, key, nullptr, in.get(), flags));
  Ptr<BIO> out(BIO_new(BIO_s_mem()));
  if (!p7 || !SMIME_write_PKCS7(out.get(), p7.get(), in.get(), flags))
    throw SecurityError("cannot sign (S/MIME): " + LastError());
  return BioText(out.get());
}

bool VerifySmime(const std::string& path, X509* ca, std::string* content, std::string* why) {
  Ptr<BIO> in(BIO_new_file(path.c_str(), "r"));
  if (!in) {
    *why = "cannot be read (missing?)";
    return false;
  }
  BIO* indata_raw = nullptr;
  Ptr<PKCS7> p7(SMIME_read_PKCS7(in.get(), &indata_raw));
  Ptr<BIO> indata(indata_raw);
  if (!p7) {
    *why = "is not an S/MIME signed document: " + LastError();
    return false;
  }
  Ptr<X509_STORE> store(X509_STORE_new());
  X509_STORE_add_cert(store.get(), ca);
  Ptr<BIO> out(BIO_new(BIO_s_mem()));
  if (!PKCS7_verify(p7.get(), nullptr, store.get(), indata.get(), out.get(), PKCS7_TEXT)) {
    *why = "signature does not verify (" + LastError() + ")";
    return false;
  }
  *content = BioText(out.get());
  return true;
}

int VerifyAgainst(X509* cert, X509* ca) {
  Ptr<X509_STORE> store(X509_STORE_new());
  X509_STORE_add_cert(store.get(), ca);
  Ptr<X509_STORE_CTX> ctx(X509_STORE_CTX_new());
  X509_STORE_CTX_init(ctx.get(), store.get(), cert, nullptr);
  const int ok = X509_verify_cert(ctx.get());
  const int err = X509_STORE_CTX_get_error(ctx.get());
  ERR_clear_error();
  return ok == 1 ? 0 : (err ? err : X509_V_ERR_UNSPECIFIED);
}

std::string CertificateError(int err, const std::string& cert_path, X509* cert, const std::string& ca_path) {
  switch (err) {
    case X509_V_ERR_CERT_HAS_EXPIRED:
      return "certificate " + cert_path + " expired on " + NotAfter(cert) + " UTC";
    case X509_V_ERR_CERT_NOT_YET_VALID:
      return "certificate " + cert_path + " is not valid before " + NotBefore(cert) + " UTC";
    case X509_V_ERR_UNABLE_TO_GET_ISSUER_CERT_LOCALLY:
    case X509_V_ERR_UNABLE_TO_VERIFY_LEAF_SIGNATURE:
    case X509_V_ERR_CERT_SIGNATURE_FAILURE:
      return "certificate " + cert_path + " was not issued by the identity CA " + ca_path +
             " (a foreign certificate, issuer '" + IssuerOf(cert) + "')";
    default:
      return "certificate " + cert_path + " does not verify against " + ca_path + ": " +
             X509_verify_cert_error_string(err);
  }
}

std::string SubjectOf(X509* cert) {
  Ptr<BIO> b(BIO_new(BIO_s_mem()));
  X509_NAME_print_ex(b.get(), X509_get_subject_name(cert), 0, XN_FLAG_RFC2253 & ~ASN1_STRFLGS_ESC_MSB);
  return BioText(b.get());
}

std::string IssuerOf(X509* cert) {
  Ptr<BIO> b(BIO_new(BIO_s_mem()));
  X509_NAME_print_ex(b.get(), X509_get_issuer_name(cert), 0, XN_FLAG_RFC2253 & ~ASN1_STRFLGS_ESC_MSB);
  return BioText(b.get());
}

std::string NotBefore(X509* cert) { return TimeText(X509_get0_notBefore(cert)); }
std::string NotAfter(X509* cert) { return TimeText(X509_get0_notAfter(cert)); }

double DaysLeft(X509* cert) {
  int days = 0, secs = 0;
  if (!ASN1_TIME_diff(&days, &secs, nullptr, X509_get0_notAfter(cert))) return 0;
  return days + secs / 86400.0;
}

}  // namespace semvs::security::ossl
