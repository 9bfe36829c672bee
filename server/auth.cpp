#include "auth.hpp"

#include <openssl/crypto.h>
#include <openssl/sha.h>
#include <sys/random.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace magalign {

namespace {

constexpr std::size_t kIdBytes = 8, kSaltBytes = 16, kSecretBytes = 32;

std::string hex(const unsigned char* p, std::size_t n) {
  static const char digits[] = "0123456789abcdef";
  std::string out;
  for (std::size_t i = 0; i < n; ++i) {
    out += digits[p[i] >> 4];
    out += digits[p[i] & 15];
  }
  return out;
}

std::string random_hex(std::size_t bytes) {
  unsigned char buf[64];
  std::size_t got = 0;
  while (got < bytes) {
    const ssize_t n = getrandom(buf + got, bytes - got, 0);
    if (n < 0 && errno != EINTR) throw std::runtime_error(std::string("getrandom failed: ") + std::strerror(errno));
    if (n > 0) got += static_cast<std::size_t>(n);
  }
  return hex(buf, bytes);
}

bool is_hex(std::string_view s, std::size_t digits) {
  if (s.size() != digits) return false;
  for (char c : s)
    if (!((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'))) return false;
  return true;
}

std::string unhex(std::string_view s) {
  std::string out;
  for (std::size_t i = 0; i + 1 < s.size(); i += 2) {
    auto v = [](char c) { return c <= '9' ? c - '0' : c - 'a' + 10; };
    out += static_cast<char>(v(s[i]) * 16 + v(s[i + 1]));
  }
  return out;
}

std::string salted_hash(const std::string& salt_hex, const std::string& secret) {
  return sha256_hex(unhex(salt_hex) + secret);
}

}  // namespace

std::string sha256_hex(std::string_view bytes) {
  unsigned char digest[SHA256_DIGEST_LENGTH];
  SHA256(reinterpret_cast<const unsigned char*>(bytes.data()), bytes.size(), digest);
  return hex(digest, sizeof digest);
}

NewToken make_token() {
  NewToken t;
  t.stored.id = random_hex(kIdBytes);
  t.stored.salt = random_hex(kSaltBytes);
  const std::string secret = random_hex(kSecretBytes);
  t.stored.hash = salted_hash(t.stored.salt, secret);
  t.text = "mag_" + t.stored.id + "_" + secret;
  return t;
}

std::optional<TokenParts> parse_token(std::string_view text) {
  if (text.size() != 4 + 2 * kIdBytes + 1 + 2 * kSecretBytes || text.substr(0, 4) != "mag_" ||
      text[4 + 2 * kIdBytes] != '_')
    return std::nullopt;
  const std::string_view id = text.substr(4, 2 * kIdBytes), secret = text.substr(5 + 2 * kIdBytes);
  if (!is_hex(id, 2 * kIdBytes) || !is_hex(secret, 2 * kSecretBytes)) return std::nullopt;
  return TokenParts{std::string(id), std::string(secret)};
}

bool token_matches(const StoredToken& stored, const std::string& secret) {
  const std::string h = salted_hash(stored.salt, secret);
  return h.size() == stored.hash.size() && CRYPTO_memcmp(h.data(), stored.hash.data(), h.size()) == 0;
}

bool is_valid_user_name(std::string_view name) {
  if (name.empty() || name.size() > 32) return false;
  for (std::size_t i = 0; i < name.size(); ++i) {
    const char c = name[i];
    const bool alnum = (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9');
    if (!alnum && (i == 0 || (c != '.' && c != '_' && c != '-'))) return false;
  }
  return true;
}

}  // namespace magalign
