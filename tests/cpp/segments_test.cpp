#include "ctrkit/segments.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "test_robots.hpp"

using namespace ctrkit;
using namespace ctrkit::testing;

namespace {
unsigned bit(int i) { return 1u << i; }
}  // namespace

TEST(Segments, Dupont2010BreaksAtEverySectionBoundaryAndTubeEnd) {
  Robot r = dupont2010();
  SegmentTable t(r);
  const double d[3] = {0.0, 0.0, -0.05};
  IntegrationSettings settings;
  t.build(d, settings);
  const auto& s = t.segments();
  ASSERT_EQ(s.size(), 6u);
  const double expected[7] = {-0.05, 0.0, 0.018, 0.136, 0.150, 0.168, 0.193};
  for (size_t k = 0; k < s.size(); ++k) {
    EXPECT_NEAR(s[k].s0, expected[k], 1e-15);
    EXPECT_NEAR(s[k].s1, expected[k + 1], 1e-15);
  }
  EXPECT_DOUBLE_EQ(t.s_min(), -0.05);
  EXPECT_NEAR(t.s_max(), 0.193, 1e-15);
  EXPECT_EQ(t.tip_tube(), 2);

  // s < 0: tube 3 alone, twisting only.
  EXPECT_FALSE(s[0].bending);
  EXPECT_EQ(s[0].count, 1);
  EXPECT_EQ(s[0].steps, 0);
  EXPECT_EQ(s[0].proximal_ends, bit(2));
  // [0, 18 mm]: only tube 1 is curved -> closed form.
  EXPECT_TRUE(s[1].bending);
  EXPECT_EQ(s[1].count, 3);
  EXPECT_EQ(s[1].steps, 0);
  EXPECT_EQ(s[1].curved, 0);
  EXPECT_EQ(s[1].proximal_ends, bit(0) | bit(1));
  // Two or three curved tubes -> integrated, at least length / max_step steps.
  for (int k : {2, 3, 4}) {
    EXPECT_GE(s[k].steps, static_cast<int>(std::ceil((s[k].s1 - s[k].s0) / settings.max_step)));
    EXPECT_EQ(s[k].curved, -1);
  }
  EXPECT_EQ(s[3].distal_ends, bit(0));  // tube 1 ends at 150 mm
  EXPECT_EQ(s[4].distal_ends, bit(1));  // tube 2 at 168 mm
  EXPECT_EQ(s[5].distal_ends, bit(2));  // tube 3 is the tip
  EXPECT_EQ(s[5].count, 1);
  EXPECT_EQ(s[5].curved, 2);
  // Relative curvature weights: tube 3 alone -> kk / K = kappa.
  EXPECT_NEAR(s[5].kk_over_K[0], 1.0 / 0.035, 1e-12);
}

TEST(Segments, TighterSettingsGiveMoreSteps) {
  Robot r = dupont2010();
  SegmentTable coarse(r), fine(r);
  const double d[3] = {0.0, 0.0, -0.075};
  IntegrationSettings a, b;
  b.max_turn = a.max_turn / 2;
  b.max_step = a.max_step / 2;
  coarse.build(d, a);
  fine.build(d, b);
  EXPECT_GE(fine.total_steps(), 2 * coarse.total_steps() - static_cast<int>(coarse.segments().size()));
}

TEST(Segments, ExtraBreaksSplitAndNearDuplicatesMerge) {
  Robot r = dupont2010();
  SegmentTable t(r);
  const double d[3] = {0.0, 0.0, -0.05};
  const double extra[3] = {0.05, 0.150 + 1e-14, 0.5 /* clipped to s_max */};
  t.build(d, IntegrationSettings(), extra, 3);
  ASSERT_EQ(t.segments().size(), 7u);
  EXPECT_NEAR(t.segments()[2].s1, 0.05, 1e-15);
  EXPECT_NEAR(t.segments().back().s1, 0.193, 1e-15);
}

TEST(Segments, RejectsBadSettings) {
  Robot r = dupont2010();
  SegmentTable t(r);
  const double d[3] = {0.0, 0.0, -0.05};
  IntegrationSettings s;
  s.max_step = 0.0;
  EXPECT_THROW(t.build(d, s), std::invalid_argument);
  s = IntegrationSettings();
  s.max_turn = std::nan("");
  EXPECT_THROW(t.build(d, s), std::invalid_argument);
  s = IntegrationSettings();
  s.order = 5;
  try {
    t.build(d, s);
    ADD_FAILURE() << "order 5 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("order must be 4 or 6, got 5"), std::string::npos) << e.what();
  }
  for (double tol : {-1e-9, 1e-13, 0.01, std::nan("")}) {
    s = IntegrationSettings::for_tolerance(tol);
    EXPECT_THROW(t.build(d, s), std::invalid_argument) << tol;
  }
}

// A tolerance picks each coupled segment's order and steps: tighter ones get more
// steps, and from some tolerance on the sixth order (fewer steps than the fourth).
TEST(Segments, ToleranceChoosesTheOrderAndTheSteps) {
  Robot r = dupont2010();
  SegmentTable t(r);
  const double d[3] = {0.0, 0.0, -0.075};
  auto coupled = [&](int order) {
    int steps = 0;
    for (const Segment& seg : t.segments())
      if (seg.steps > 0 && seg.order == order) steps += seg.steps;
    return steps;
  };
  t.build(d, IntegrationSettings::for_tolerance(1e-5));
  const int loose4 = coupled(4), loose6 = coupled(6);
  EXPECT_GT(loose4, 0);
  EXPECT_EQ(loose6, 0);
  t.build(d, IntegrationSettings::for_tolerance(1e-11));
  EXPECT_EQ(coupled(4), 0);
  EXPECT_GT(coupled(6), loose4);
  // The explicit order applies to every coupled segment.
  IntegrationSettings six;
  six.order = 6;
  t.build(d, six);
  EXPECT_EQ(coupled(4), 0);
  EXPECT_GT(coupled(6), 0);
}

TEST(Segments, FullyRetractedTubeOnlyTwists) {
  Robot r = dupont2010();
  SegmentTable t(r);
  const double d[3] = {0.0, 0.0, -0.30};  // tube 3 (243 mm) ends at s = -57 mm
  t.build(d, IntegrationSettings());
  EXPECT_EQ(t.tip_tube(), 1);
  EXPECT_NEAR(t.s_max(), 0.168, 1e-15);
  for (const Segment& s : t.segments())
    if (s.s1 <= 0.0) EXPECT_FALSE(s.bending);
}
