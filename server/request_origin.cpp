#include "request_origin.hpp"

#include <arpa/inet.h>

#include <algorithm>
#include <sstream>

namespace magalign {

std::string header_lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

std::string header_trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t");
  if (b == std::string::npos) return "";
  return s.substr(b, s.find_last_not_of(" \t") - b + 1);
}


namespace {

bool listed(const std::string& name, const std::vector<std::string>& list) {
  return std::any_of(list.begin(), list.end(), [&](const std::string& a) { return host_name(a) == name; });
}

bool ip_literal(const std::string& name) {
  unsigned char buf[16];
  return inet_pton(AF_INET, name.c_str(), buf) == 1 || inet_pton(AF_INET6, name.c_str(), buf) == 1;
}

}  // namespace

std::string host_name(const std::string& host) {
  std::string h = header_lower(header_trim(host));
  if (!h.empty() && h[0] == '[') {
    const auto close = h.find(']');
    return close == std::string::npos ? h : h.substr(1, close - 1);
  }
  if (std::count(h.begin(), h.end(), ':') == 1) h = h.substr(0, h.find(':'));
  while (!h.empty() && h.back() == '.') h.pop_back();
  return h;
}

bool host_allowed(const std::string& host, const std::vector<std::string>& allowed) {
  const std::string name = host_name(host);
  if (name.empty()) return false;
  return ip_literal(name) || name == "localhost" || listed(name, allowed);
}

bool origin_allowed(const std::string& origin, const std::string& host, const std::vector<std::string>& allowed) {
  const auto scheme = origin.find("://");
  if (scheme == std::string::npos) return false;  // "null" and the like
  const std::string rest = header_lower(header_trim(origin.substr(scheme + 3)));
  if (rest.empty() || rest.find('/') != std::string::npos) return false;
  return rest == header_lower(header_trim(host)) || listed(host_name(rest), allowed);
}

std::string client_address(const std::vector<std::string>& trusted, const std::string& peer,
                           const std::string& forwarded_for) {
  const auto is_trusted = [&](const std::string& a) { return std::find(trusted.begin(), trusted.end(), a) != trusted.end(); };
  if (!is_trusted(peer) || header_trim(forwarded_for).empty()) return peer;
  std::vector<std::string> hops;
  std::istringstream in(forwarded_for);
  for (std::string item; std::getline(in, item, ',');)
    if (!header_trim(item).empty()) hops.push_back(header_trim(item));
  for (auto it = hops.rbegin(); it != hops.rend(); ++it)
    if (!is_trusted(*it)) return *it;
  return hops.empty() ? peer : hops.front();
}

}  // namespace magalign
