#pragma once
// The run's summary scalars as a declared table (the fourth kind of record beside the
// particle, turn and control tables of run/result_tables.hpp): each top-level number,
// flag or word of summary.json, with its unit and meaning. summary.json, its `units`
// object, the sextant.Run properties of the same names and the docs page of outputs
// iterate over it (tests/python/test_tables.py checks all three). The nested entries of
// summary.json (beams, rate_vs_delta, families, map, numerics, warnings) have their own
// tables or are written beside these.
#include <cstdint>
#include <vector>

#include <nlohmann/json.hpp>

#include "sextant/app/runner.hpp"
#include "sextant/io/output.hpp"
#include "sextant/run/result_tables.hpp"

namespace sextant {

/// summary.json's scalars, in no particular order (a JSON object's keys are sorted).
const std::vector<Column<RunOutcome>>& summary_columns();

/// One cell as JSON: an integer, a boolean, text, or a real (null when not finite).
template <class Row>
nlohmann::json json_cell(const Column<Row>& c, const Row& r, std::size_t family = 0) {
  switch (c.kind) {
    case ColumnKind::Text:
      return c.text(r);
    case ColumnKind::Integer:
      return static_cast<int64_t>(c.value(r, family));
    case ColumnKind::Boolean:
      return c.value(r, family) != 0.0;
    case ColumnKind::Real:
      break;
  }
  return number_or_null(c.value(r, family));
}
}  // namespace sextant
