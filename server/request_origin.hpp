// Who a request comes from and which name it was sent to: the checks behind the Host and
// Origin rules and the per-address rate limit (docs/deploy.md, "Reverse proxy"). Plain
// strings in, no HTTP library.
#pragma once

#include <string>
#include <vector>

namespace magalign {

// A header name or value in ASCII lower case; without its leading and trailing blanks.
std::string header_lower(std::string s);
std::string header_trim(const std::string& s);

// Whether a Host header (name or address, with or without a port) names this daemon: an IP
// literal, localhost, or one of allowed (case-insensitive). A DNS-rebinding page sends its
// own name, which is none of these.
bool host_allowed(const std::string& host, const std::vector<std::string>& allowed);

// The name part of a Host header or of an origin's host[:port], lower case, without port
// and brackets.
std::string host_name(const std::string& host);

// Whether an Origin header (scheme://host[:port]) is this daemon's own page as reached
// through host (the request's Host header), or one of allowed.
bool origin_allowed(const std::string& origin, const std::string& host, const std::vector<std::string>& allowed);

// The client's address: peer itself, unless peer is one of trusted (a reverse proxy); then
// the rightmost address of X-Forwarded-For that is not a trusted proxy.
std::string client_address(const std::vector<std::string>& trusted, const std::string& peer,
                           const std::string& forwarded_for);

}  // namespace magalign
