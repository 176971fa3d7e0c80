#pragma once
// The figures of the report: their data (CSV), their gnuplot scripts, and the model-against-data
// agreement figures computed on the way. Internal to report/.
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

struct FigureContext {
  const records::RunRecord* run = nullptr;
  const constitutive::ModelParameters* params = nullptr;
  const ReportOptions* options = nullptr;
  std::vector<const records::TestRecord*> tests;  // the complete tests, in run order
};

struct FigureSet {
  std::vector<FigureData> figures;
  std::vector<std::string> skipped;  // "figure 4a: ..." with the reason
  std::vector<AgreementFigures> agreement;
};

FigureSet BuildFigures(const FigureContext& ctx);

}  // namespace demcal::report::detail
