// libFuzzer target: any bytes as the body of POST /jobs and POST /sweeps and as a spec
// file of the command line (parse_spec). Each must answer a RequestError or SpecError
// (a 400) or a value; anything else (a crash, another exception, a sanitizer report,
// a hang) is a finding. Run by tests/fuzz/run_fuzz.sh (docs/VALIDATION.md, "Fuzzing").
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <memory>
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
  // Clump shapes computed once and kept across inputs (as one request's checks share
  // them): mutations that keep a shape skip its integration, new shapes are still
  // computed. Bounded, so that memory does not grow with the run.
  static auto volumes = std::make_unique<ShapeVolumes>();
  if (volumes->computed() > 500) volumes = std::make_unique<ShapeVolumes>();
  try {
    (void)parse_submission(body, limits, volumes.get());
  } catch (const RequestError&) {
  }
  try {
    (void)parse_sweep(body, limits, volumes.get());
  } catch (const RequestError&) {
  }
  try {
    (void)parse_spec(body, volumes.get());
  } catch (const SpecError&) {
  }
  return 0;
}
