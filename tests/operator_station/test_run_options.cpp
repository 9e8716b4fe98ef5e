// Options of a station run that choose a model: the flat end mill's on the
// analytic bump (exact, or the thesis's Appendix B.2 approximation).

#include <gtest/gtest.h>

#include <string>

#include "run_setup.hpp"

namespace telemill {
namespace {

std::string error_of(const RunSpec& spec) {
  try {
    make_run(spec);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(RunOptions, TheThesisFlatModelReachesTheStencil) {
  RunSpec spec;
  spec.task = "trace-bump";
  spec.scene = "bump-flat";
  spec.duration_s = 1.0;
  EXPECT_EQ(make_run(spec)->stencil->describe().find("thesis approximation"), std::string::npos);
  spec.flat_model = FlatBumpModel::thesis_approx;
  auto run = make_run(spec);
  EXPECT_NE(run->stencil->describe().find("thesis approximation"), std::string::npos) << run->stencil->describe();
  EXPECT_NE(run->meta_json().find("\"flat_model\": \"thesis\""), std::string::npos);
}

TEST(RunOptions, TheThesisFlatModelIsRefusedWhereItDoesNotApply) {
  RunSpec spec;
  spec.task = "trace-bump";
  spec.flat_model = FlatBumpModel::thesis_approx;
  spec.scene = "bump-ball";
  EXPECT_NE(error_of(spec).find("--flat-model thesis: Appendix B.2 approximates a flat end mill on the bump"),
            std::string::npos)
      << error_of(spec);
  spec.scene = "thin-wall";
  EXPECT_NE(error_of(spec).find("scene 'thin-wall' has no bump"), std::string::npos) << error_of(spec);
  spec.scene = "part.stl";
  EXPECT_NE(error_of(spec).find("--flat-model thesis: applies to the analytic bump (bump-flat), not to the scene "
                                "file part.stl"),
            std::string::npos)
      << error_of(spec);
}

TEST(RunOptions, FlatModelNamesParse) {
  EXPECT_EQ(flat_bump_model_from_string("exact"), FlatBumpModel::exact);
  EXPECT_EQ(flat_bump_model_from_string("thesis"), FlatBumpModel::thesis_approx);
  EXPECT_EQ(to_string(FlatBumpModel::thesis_approx), "thesis");
  EXPECT_THROW(flat_bump_model_from_string("thesis_approx"), std::invalid_argument);
}

}  // namespace
}  // namespace telemill
