// JSON Pointers (RFC 6901) and the dotted spec paths users write ("alignment.field_T"):
// how every error names the place of a problem.
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace magalign {

// One key as a pointer token, ~ and / escaped (without the leading /).
std::string pointer_token(std::string_view key);

// "alignment.field_T" -> {"alignment", "field_T"}; empty keys are kept ("a..b" has three).
std::vector<std::string> split_dotted(std::string_view dotted);

// "alignment.field_T" -> "/alignment/field_T".
std::string pointer_of_dotted(std::string_view dotted);

}  // namespace magalign
