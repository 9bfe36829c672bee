// Reading a CSV file with a header row (RFC 4180 quotes, as sweep.csv writes them): the
// input of `magalign plot`.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace magalign {

struct CsvTable {
  std::vector<std::string> columns;
  std::vector<std::vector<std::string>> rows;  // cells as text, as many as columns

  // The index of a column; std::invalid_argument naming the file and its columns if none.
  std::size_t column(const std::string& name, const std::filesystem::path& file) const;
};

// The cells of one line; false when a quoted cell is not closed on it.
bool split_csv_line(const std::string& line, std::vector<std::string>& cells);

// Throws FileError for a file that cannot be read, is empty, or has a broken line.
CsvTable read_csv(const std::filesystem::path& file);

}  // namespace magalign
