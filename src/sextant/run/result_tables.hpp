#pragma once
// The results as declared tables: each record type has one column list, here, with each
// column's name, unit, meaning and getter. particles.csv, timeseries.csv, run.h5 (with
// units), summary.json's per-beam entries, the docs page of outputs and the Python
// views (sextant.Run) all iterate over these lists, so a column is added in one row and
// appears everywhere (tests/python/test_tables.py checks every output against them).
#include <cstddef>
#include <cstdint>
#include <ostream>
#include <string>
#include <vector>

#include "sextant/control/control_system.hpp"
#include "sextant/diagnostics/monitor_record.hpp"
#include "sextant/diagnostics/turn_record.hpp"
#include "sextant/optics/spin_optics.hpp"
#include "sextant/run/beam_run.hpp"

namespace sextant {

enum class ColumnKind { Real, Integer, Text, Boolean };

/// One column of the rows of type Row.
template <class Row>
struct Column {
  const char* name;
  const char* unit;  // SI, "1" for dimensionless, "" for text
  const char* meaning;
  ColumnKind kind = ColumnKind::Real;
  // Real, Integer and Boolean (1 or 0) columns: the value (family: which sextupole family, for per_family
  // columns of the control table; 0 otherwise).
  double (*value)(const Row&, std::size_t family) = nullptr;
  std::string (*text)(const Row&) = nullptr;  // Text columns
  // Control samples: one column per sextupole family, NAME for the first, NAME_2, ...
  bool per_family = false;
  // Rows rebuilt from their numbers (a scan's rows summed over MPI ranks): the inverse
  // of value.
  void (*set)(Row&, double) = nullptr;
  // Columns written only for some rows (summary.json's optional scalars): nullptr for
  // always.
  bool (*present)(const Row&) = nullptr;
};

/// Per particle (particles.csv, run.h5 /particle_results, Run.particles), in file order.
/// particles.csv adds `index` (the row) before and `beam` (the beam's name) after.
const std::vector<Column<ParticleResult>>& particle_columns();
/// Beam means per turn (run.h5 /turn, Run.turns).
const std::vector<Column<TurnSample>>& turn_columns();
/// Per controller period (timeseries.csv, run.h5 /control, Run.control).
const std::vector<Column<ControlSample>>& control_columns();
/// Per beam, its figures (summary.json beams.NAME, Run.beams[NAME]).
const std::vector<Column<BeamResult>>& beam_columns();

/// Spin on the closed orbit, per beam (sextant optics --spin, Ring.spin_optics).
const std::vector<Column<BeamSpinOptics>>& spin_optics_columns();

/// Per turn at a monitor (run.h5 /monitors/NAME, Run.monitors): columns of the series.
struct SeriesColumn {
  const char* name;
  const char* unit;
  const char* meaning;
  const std::vector<double>& (*values)(const MonitorSeries&);
};
const std::vector<SeriesColumn>& monitor_columns();

/// A column's name for family `family` (0-based): NAME, NAME_2, ...
template <class Row>
std::string column_name(const Column<Row>& c, std::size_t family) {
  return family == 0 ? std::string(c.name) : std::string(c.name) + "_" + std::to_string(family + 1);
}

/// A text cell of a CSV file (RFC 4180): as it is, or in double quotes (a quote doubled)
/// when it holds a comma, a quote or a line break (an element name with a comma gave 18
/// fields under a 17-field header).
inline std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\r\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char ch : s) q += ch == '"' ? std::string("\"\"") : std::string(1, ch);
  return q + "\"";
}

/// Writes a cell as the CSV files do (the stream's precision for reals, integers as
/// integers, text by csv_field).
template <class Row>
void write_cell(std::ostream& o, const Column<Row>& c, const Row& r, std::size_t family = 0) {
  if (c.kind == ColumnKind::Text)
    o << csv_field(c.text(r));
  else if (c.kind == ColumnKind::Integer)
    o << static_cast<int64_t>(c.value(r, family));
  else if (c.kind == ColumnKind::Boolean)
    o << (c.value(r, family) != 0.0 ? "true" : "false");
  else
    o << c.value(r, family);
}

/// One column of the control table for one sextupole family, as the files name it.
struct ControlCell {
  const Column<ControlSample>* column;
  std::size_t family;
  std::string name;  // NAME, or NAME_2, ... for a further family
};
/// The counting polarimeter's columns of the control table (present when
/// control.polarimeter.model = counting).
const std::vector<Column<ControlSample>>& counting_columns();
/// The control table's cells for a run of `families` families, in timeseries.csv's
/// order: every column for the first family, then the per-family columns of each
/// further family, then (`counting`) the counting polarimeter's. timeseries.csv, run.h5
/// /control and sextant.Run.control use it.
std::vector<ControlCell> control_cells(std::size_t families, bool counting = false);
/// The cells of a run's control system (none: the first family's columns).
std::vector<ControlCell> control_cells(const ControlSystem* control);

/// A Real or Integer column's values over rows.
template <class Row>
std::vector<double> column_values(const Column<Row>& c, const std::vector<Row>& rows, std::size_t family = 0) {
  std::vector<double> v;
  v.reserve(rows.size());
  for (const Row& r : rows) v.push_back(c.value(r, family));
  return v;
}

/// The column named `name` (nullptr if none).
template <class Row>
const Column<Row>* find_column(const std::vector<Column<Row>>& cols, const std::string& name) {
  for (const auto& c : cols)
    if (name == c.name) return &c;
  return nullptr;
}
}  // namespace sextant
