// libFuzzer target: any bytes as the body of POST /jobs and POST /sweeps and as a spec
// file of the command line (parse_spec). Each must answer a RequestError or SpecError
// (a 400) or a value; anything else (a crash, another exception, a sanitizer report,
// a hang) is a finding. Run by tests/fuzz/run_fuzz.sh (docs/VALIDATION.md, "Fuzzing").
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include <nlohmann/json.hpp>

#include "job_submission.hpp"
#include "spec_json.hpp"
#include "sweep.hpp"

using nlohmann::json;
using namespace magalign;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size > (1u << 20)) return 0;  // the daemon's max_body_bytes
  const json body = json::parse(data, data + size, nullptr, /*allow_exceptions=*/false);
  if (body.is_discarded()) return 0;  // not JSON: the HTTP layer answers 400 before these parsers
  const ApiLimits limits;
  try {
    (void)parse_submission(body, limits);
  } catch (const RequestError&) {
  }
  try {
    (void)parse_sweep(body, limits);
  } catch (const RequestError&) {
  }
  try {
    (void)parse_spec(body);
  } catch (const SpecError&) {
  }
  return 0;
}
