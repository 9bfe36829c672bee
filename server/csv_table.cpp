#include "csv_table.hpp"

#include <algorithm>
#include <sstream>
#include <stdexcept>

#include "result_files.hpp"

namespace magalign {

std::size_t CsvTable::column(const std::string& name, const std::filesystem::path& file) const {
  const auto it = std::find(columns.begin(), columns.end(), name);
  if (it != columns.end()) return static_cast<std::size_t>(it - columns.begin());
  std::string have;
  for (const auto& c : columns) have += (have.empty() ? "" : ", ") + c;
  throw std::invalid_argument(file.string() + " has no column \"" + name + "\"; its columns are " + have);
}

bool split_csv_line(const std::string& line, std::vector<std::string>& cells) {
  cells.assign(1, "");
  bool quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted && c == '"' && i + 1 < line.size() && line[i + 1] == '"') cells.back() += line[++i];
    else if (c == '"') quoted = !quoted;
    else if (c == ',' && !quoted) cells.emplace_back();
    else cells.back() += c;
  }
  return !quoted;
}

CsvTable read_csv(const std::filesystem::path& file) {
  std::istringstream in(read_file(file));
  CsvTable t;
  std::string line;
  for (long n = 1; std::getline(in, line); ++n) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    std::vector<std::string> cells;
    if (!split_csv_line(line, cells)) throw FileError(file, "line " + std::to_string(n) + " has a quote that is not closed");
    if (t.columns.empty()) {
      t.columns = std::move(cells);
      continue;
    }
    if (cells.size() != t.columns.size())
      throw FileError(file, "line " + std::to_string(n) + " has " + std::to_string(cells.size()) + " cells, the header " +
                                std::to_string(t.columns.size()));
    t.rows.push_back(std::move(cells));
  }
  if (t.columns.empty()) throw FileError(file, "is empty; a CSV file with a header row is needed");
  return t;
}


}  // namespace magalign
