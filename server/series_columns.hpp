// The columns of a sampled series, in the order of series.csv (kSeriesCsvHeader): the
// store's table, the API's JSON rows and the CSV all follow this one list.
#pragma once

#include <array>

#include "simulation.hpp"

namespace magalign {

// t_s and step come first; these are the columns after them.
struct SeriesValueColumn {
  const char* name;
  double Sample::*member;
};

inline constexpr std::array<SeriesValueColumn, 17> kSeriesValueColumns = {{
    {"alpha", &Sample::alpha},
    {"p2", &Sample::p2},
    {"ke_trans_J", &Sample::ke_trans_J},
    {"ke_rot_J", &Sample::ke_rot_J},
    {"e_zeeman_J", &Sample::e_zeeman_J},
    {"e_dipolar_J", &Sample::e_dipolar_J},
    {"e_elastic_J", &Sample::e_elastic_J},
    {"e_gravity_J", &Sample::e_gravity_J},
    {"coordination", &Sample::coordination},
    {"max_overlap_d", &Sample::max_overlap_d},
    {"sliding_fraction", &Sample::sliding_fraction},
    {"bed_height_d", &Sample::bed_height_d},
    {"packing_fraction", &Sample::packing_fraction},
    {"lid_height_d", &Sample::lid_height_d},
    {"rms_speed_m_s", &Sample::rms_speed_m_s},
    {"alpha_moment", &Sample::alpha_moment},
    {"magnetization", &Sample::magnetization},
}};

}  // namespace magalign
