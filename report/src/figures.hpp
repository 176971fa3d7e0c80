#pragma once
// The figures of the report: their data (CSV), their gnuplot scripts, and the model-against-data
// agreement figures computed on the way. Internal to report/.
//
// No text of the records reaches a script: tests are selected by their number (the CSV column
// test_index), their names reach gnuplot only as data (fig. 1's labels), and every string in a
// script is one of the report's own, written as a gnuplot single-quoted string.
#include <deque>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "demcal/constitutive/parameters.hpp"
#include "demcal/records/record.hpp"
#include "demcal/report/report.hpp"

namespace demcal::report::detail {

struct FigureData {
  FigureInfo info;
  std::vector<std::pair<std::string, std::string>> csv;  // file name, content
  std::string script;                                    // text of info.script
};

// Where a test of FigureContext::tests comes from.
struct TestSource {
  const records::TestRecord* original = nullptr;  // in the records, with its snapshots
  std::size_t index = 0;                          // position in RunRecord::tests
  // The records' row of each row of the test as the figures see it (of a copy; for the records'
  // own test, the same rows and this is empty).
  std::vector<std::size_t> rows;
};

// The correlation matrix of the fitted parameters of the isotropic block
// ([calibration.isotropic.correlation] of the parameter file, docs/parameter-file.md): names[i]
// is the parameter of row and column i; an entry may be NaN (a parameter not determined).
struct ParameterCorrelation {
  std::vector<std::string> names;
  std::vector<std::vector<double>> matrix;  // names.size() rows of names.size() entries
};

struct FigureContext {
  const records::RunRecord* run = nullptr;
  // Of the parameter file, when it has a well-formed one (square, one name per row); nullptr
  // otherwise: figure 6's band then uses the standard errors alone.
  const ParameterCorrelation* correlation = nullptr;
  const constitutive::ModelParameters* params = nullptr;
  const ReportOptions* options = nullptr;
  // The complete tests, in run order: the records' own, or a copy without the rows where a
  // column the figures read is not finite (without snapshots: see sources).
  std::vector<const records::TestRecord*> tests;
  std::map<const records::TestRecord*, TestSource> sources;  // of every entry of `tests`
  std::deque<records::TestRecord> copies;                    // the copies `tests` points to
};

// Fills ctx->tests and ctx->sources with the complete tests of *ctx->run. Rows with a non-finite
// value in a column the figures read (time, nu, stage; p_star, C_star for ISO, UNI, D2, D3;
// eps_dev and the stress ratio for UNI, D2, D3; the fabric anisotropy for D2, D3) are left out;
// returns one warning per test and column ("test 'iso': time is NaN at row 17 and 2 more rows;
// those rows are left out of the figures").
std::vector<std::string> select_tests(FigureContext* ctx);

struct FigureSet {
  std::vector<FigureData> figures;
  std::vector<std::string> skipped;  // "figure 4a: ..." with the reason
  std::vector<AgreementFigures> agreement;
};

FigureSet build_figures(const FigureContext& ctx);

}  // namespace demcal::report::detail
