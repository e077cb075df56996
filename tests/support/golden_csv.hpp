// The recorded Gymnasium transitions of tests/data (copied from ../shared/golden/): the first
// column is the variant ("spec" or "gym"), the others are numbers printed as shortest round-trip
// decimals, so strtod gives back the exact doubles.
#pragma once

#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace simba_test {

struct GoldenTable {
  std::map<std::string, int> column;
  std::vector<std::string> variant;
  std::vector<std::vector<double>> values;

  double at(std::size_t row, const std::string& name) const {
    return values[row][static_cast<std::size_t>(column.at(name)) - 1];
  }
};

// Reads SIMBA_TEST_DATA_DIR/<file>; throws std::runtime_error if it cannot be opened.
inline GoldenTable read_golden(const std::string& file) {
  const std::string path = std::string(SIMBA_TEST_DATA_DIR) + "/" + file;
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open " + path);
  GoldenTable table;
  std::string line;
  std::getline(in, line);
  {
    std::istringstream header(line);
    std::string name;
    for (int i = 0; std::getline(header, name, ','); ++i) table.column[name] = i;
  }
  while (std::getline(in, line)) {
    std::istringstream fields(line);
    std::string field;
    std::getline(fields, field, ',');
    table.variant.push_back(field);
    std::vector<double> row;
    while (std::getline(fields, field, ',')) row.push_back(std::strtod(field.c_str(), nullptr));
    table.values.push_back(std::move(row));
  }
  return table;
}

}  // namespace simba_test
