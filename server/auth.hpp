// API tokens (docs/api.md, Authentication): random from the OS, shown once, stored only
// as a salted SHA-256 (libcrypto) and compared in constant time. A token is
// "mag_" + 16 hex digits (its id, to find the row) + "_" + 64 hex digits (the secret,
// 256 random bits: no slow hash is needed against guessing).
#pragma once

#include <optional>
#include <string>
#include <string_view>

namespace magalign {

// What the store keeps of a token.
struct StoredToken {
  std::string id;    // 16 hex digits, unique
  std::string salt;  // 32 hex digits
  std::string hash;  // SHA-256 (salt bytes || secret), 64 hex digits
};

struct NewToken {
  std::string text;  // shown to the user once
  StoredToken stored;
};

// Throws std::runtime_error when the OS has no randomness to give.
NewToken make_token();

// The id and secret of a well-formed token, else nothing.
struct TokenParts {
  std::string id, secret;
};
std::optional<TokenParts> parse_token(std::string_view text);

// Whether secret is the one stored; constant time in the secret.
bool token_matches(const StoredToken& stored, const std::string& secret);

// The lowercase hex SHA-256 of bytes.
std::string sha256_hex(std::string_view bytes);

// User names: 1 to 32 of a-z, 0-9, '.', '_', '-', starting with a letter or digit.
bool is_valid_user_name(std::string_view name);

}  // namespace magalign
