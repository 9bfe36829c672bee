#include "json_path.hpp"

namespace magalign {

std::string pointer_token(std::string_view key) {
  std::string out;
  for (char c : key) {
    if (c == '~') out += "~0";
    else if (c == '/') out += "~1";
    else out += c;
  }
  return out;
}

std::vector<std::string> split_dotted(std::string_view dotted) {
  std::vector<std::string> keys;
  std::size_t start = 0;
  while (true) {
    const auto dot = dotted.find('.', start);
    keys.emplace_back(dotted.substr(start, dot == std::string_view::npos ? std::string_view::npos : dot - start));
    if (dot == std::string_view::npos) return keys;
    start = dot + 1;
  }
}

std::string pointer_of_dotted(std::string_view dotted) {
  std::string out;
  for (const auto& k : split_dotted(dotted)) out.append("/").append(pointer_token(k));
  return out;
}

}  // namespace magalign
