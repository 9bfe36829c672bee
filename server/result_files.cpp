#include "result_files.hpp"

#include <cerrno>
#include <charconv>
#include <cstring>
#include <fstream>
#include <sstream>

#include "series_columns.hpp"

namespace magalign {

using nlohmann::json;

namespace {

json stage_times_json(const StageTimes& t, int n_bodies) {
  return {
      {"neighbours_s", t.neighbours_s}, {"contacts_s", t.contacts_s},   {"dipoles_s", t.dipoles_s},
      {"walls_s", t.walls_s},           {"field_s", t.field_s},         {"integrate_s", t.integrate_s},
      {"observe_s", t.observe_s},
      {"total_s", t.total_s},           {"steps", t.steps},
      {"particle_steps_per_s", t.particle_steps_per_s(n_bodies)},
  };
}

void put(std::string& line, double x) {
  char buf[32];
  auto r = std::to_chars(buf, buf + sizeof buf, x);
  line.append(buf, r.ptr);
}

}  // namespace

json summary_to_json(const Summary& s, const Spec& spec, double wall_s) {
  json j = {
      {"name", spec.name},
      {"seed", spec.seed},
      {"n_bodies", s.n_bodies},
      // stage 1
      {"dt_packing_s", s.dt_packing_s},
      {"dt_packing_min_s", s.dt_packing_min_s},
      {"steps_packing", s.steps_packing},
      {"packing_time_s", s.packing_time_s},
      {"lid_height_d", s.lid_height_d},
      {"bed_height_d", s.bed_height_d},
      {"packing_fraction_lid", s.packing_fraction_lid},
      {"packing_fraction_bed", s.packing_fraction_bed},
      {"coordination_packed", s.coordination_packed},
      {"packing_fraction_bulk", s.packing_fraction_bulk},
      {"packing_fraction_slices", s.packing_fraction_slices},
      {"coordination_packed_gap", s.coordination_packed_gap},
      {"settled", s.settled},
      {"rms_speed_packed_m_s", s.rms_speed_packed_m_s},
      // stage 2
      {"dt_alignment_s", s.dt_alignment_s},
      {"steps_alignment", s.steps_alignment},
      {"alignment_time_s", s.alignment_time_s},
      {"plateaued", s.plateaued},
      {"alpha_initial", s.alpha_initial},
      {"alpha_final", s.alpha_final},
      {"alpha_max", s.alpha_max},
      {"p2_final", s.p2_final},
      {"t90_s", s.t90_s < 0 ? json(nullptr) : json(s.t90_s)},
      {"t90_stay_s", s.t90_stay_s < 0 ? json(nullptr) : json(s.t90_stay_s)},
      {"alpha_mean_last10", s.alpha_mean_last10},
      {"alpha_moment_final", s.alpha_moment_final},
      {"magnetization_final", s.magnetization_final},
      {"remanence_T", s.remanence_T < 0 ? json(nullptr) : json(s.remanence_T)},
      {"cos_histogram", {{"lo", -1.0}, {"hi", 1.0}, {"counts", s.cos_histogram}}},
      {"coordination_final", s.coordination_final},
      {"sliding_fraction_final", s.sliding_fraction_final},
      {"size_class_diameter_d", s.size_class_diameter_d},
      {"alpha_by_size_class", s.alpha_by_size_class},
      {"normal_damping_ratio", s.normal_damping_ratio},
      {"contact_time_alignment_s", s.contact_time_alignment_s},
      // cost
      {"time_packing", stage_times_json(s.time_packing, s.n_bodies)},
      {"time_alignment", stage_times_json(s.time_alignment, s.n_bodies)},
      {"particle_steps_per_s", overall_particle_steps_per_s(s)},
      {"wall_time_s", wall_s},
  };
  return j;
}

json run_result_to_json(const RunResult& r) {
  return {
      {"status", status_name(r.status)},
      {"reason", r.reason},
      {"stage", stage_name(r.stage)},
      {"step", r.step},
  };
}

std::string series_csv_header() {
  std::string h = "t_s,step";
  for (const auto& c : kSeriesValueColumns) h += std::string(",") + c.name;
  return h;
}

void append_series_csv_row(std::string& line, const Sample& s) {
  put(line, s.t_s);
  line += ',';
  line += std::to_string(s.step);
  for (const auto& c : kSeriesValueColumns) {
    line += ',';
    put(line, s.*c.member);
  }
  line += '\n';
}

void write_series_csv(std::ostream& out, const std::vector<Sample>& samples) {
  out << series_csv_header() << '\n';
  std::string line;
  for (const Sample& s : samples) {
    line.clear();
    append_series_csv_row(line, s);
    out << line;
  }
}

double overall_particle_steps_per_s(const Summary& s) {
  const double steps = static_cast<double>(s.time_packing.steps + s.time_alignment.steps);
  const double busy_s = s.time_packing.total_s + s.time_alignment.total_s;
  return busy_s > 0 ? s.n_bodies * steps / busy_s : 0.0;
}

FileError::FileError(const std::filesystem::path& path, const std::string& what)
    : std::runtime_error(path.string() + ": " + what), path_(path) {}

void write_file_atomic(const std::filesystem::path& path, const std::string& content) {
  std::filesystem::path tmp = path;
  tmp += ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) throw FileError(tmp, std::string("cannot open for writing: ") + std::strerror(errno));
    f.write(content.data(), static_cast<std::streamsize>(content.size()));
    f.flush();
    if (!f) throw FileError(tmp, std::string("write failed: ") + std::strerror(errno));
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    const std::string why = ec.message();
    std::filesystem::remove(tmp, ec);
    throw FileError(path, "cannot rename the temporary file into place: " + why);
  }
}

std::string read_file(const std::filesystem::path& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw FileError(path, "is a directory, expected a file");
  std::ifstream f(path, std::ios::binary);
  if (!f) throw FileError(path, std::string("cannot open for reading: ") + std::strerror(errno));
  std::ostringstream ss;
  ss << f.rdbuf();
  if (f.bad()) throw FileError(path, "read failed");
  return ss.str();
}

}  // namespace magalign
