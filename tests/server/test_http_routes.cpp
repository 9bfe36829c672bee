// The route table of HttpApi, the paths of the OpenAPI document it serves and the route
// headings of docs/api.md name the same routes with the same methods: the daemon tests
// read the routes from the served document, so none of the three can lose one.
#include <algorithm>
#include <cctype>
#include <fstream>
#include <regex>
#include <set>
#include <string>
#include <utility>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "http_api.hpp"

namespace magalign {
namespace {

using json = nlohmann::json;
using Routes = std::set<std::pair<std::string, std::string>>;  // (path under /api/v1, METHOD)

const std::string kApi = "/api/v1";

std::string upper(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::toupper(c); });
  return s;
}

Routes table_routes() {
  Routes out;
  for (const HttpApi::RouteInfo& r : HttpApi::route_table()) {
    // The root /metrics is the same route as /api/v1/metrics (docs/api.md: "also at /metrics").
    const std::string path = r.pattern.rfind(kApi, 0) == 0 ? r.pattern.substr(kApi.size()) : r.pattern;
    for (const std::string& m : r.methods) out.insert({path, m});
  }
  return out;
}

TEST(HttpRoutes, OpenApiPathsAreTheRouteTable) {
  const json doc = json::parse(kOpenApiJson);
  ASSERT_EQ(doc["servers"][0].value("url", ""), kApi) << "the paths are relative to " << kApi;
  static const std::set<std::string> methods = {"get", "put", "post", "delete", "options", "head", "patch", "trace"};
  Routes paths;
  for (const auto& [path, item] : doc["paths"].items())
    for (const auto& [key, op] : item.items())
      if (methods.count(key)) {
        paths.insert({path, upper(key)});
        EXPECT_TRUE(op.contains("responses")) << key << " " << path << " has no responses";
      }
  EXPECT_EQ(paths, table_routes());
}

TEST(HttpRoutes, ApiDocHeadingsAreTheRouteTable) {
  std::ifstream in(MAGALIGN_API_DOC);
  ASSERT_TRUE(in) << "cannot read " << MAGALIGN_API_DOC;
  // "### GET /jobs/{id}/summary — the result"
  static const std::regex heading(R"(### ([A-Z]+) (/\S*).*)");
  Routes headings;
  std::smatch m;
  for (std::string line; std::getline(in, line);)
    if (std::regex_match(line, m, heading)) headings.insert({m[2].str(), m[1].str()});
  EXPECT_EQ(headings, table_routes());
}

}  // namespace
}  // namespace magalign
