#include "records.hpp"

namespace magalign {

const char* stage_name(Stage s) {
  switch (s) {
    case Stage::packing: return "packing";
    case Stage::alignment: return "alignment";
    case Stage::done: return "done";
  }
  return "?";
}

const char* status_name(RunStatus s) {
  switch (s) {
    case RunStatus::completed: return "completed";
    case RunStatus::cancelled: return "cancelled";
    case RunStatus::failed: return "failed";
  }
  return "?";
}

double StageTimes::particle_steps_per_s(int n_bodies) const {
  return total_s > 0 ? double(steps) * n_bodies / total_s : 0;
}

}  // namespace magalign
