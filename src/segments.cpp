#include "ctrkit/segments.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include "number_text.hpp"

namespace ctrkit {
namespace {
// Breaks closer than this (m) are one break: it keeps rounding in the offsets
// from creating zero-length segments.
constexpr double kBreakTolerance = 1e-12;
}  // namespace

SegmentTable::SegmentTable(const Robot& robot, int extra_breaks) : robot_(&robot) {
  size_t nbreaks = 1 + static_cast<size_t>(std::max(extra_breaks, 0));
  for (int i = 0; i < robot.num_tubes(); ++i) nbreaks += robot.tube(i).sections.size() + 1;
  breaks_.reserve(nbreaks);
  segments_.reserve(nbreaks);
}

int SegmentTable::total_steps() const {
  int total = 0;
  for (const Segment& s : segments_) total += s.steps > 0 ? s.steps : 1;
  return total;
}

void SegmentTable::build(const double* offset, const IntegrationSettings& settings,
                         const double* extra, int num_extra) {
  if (!(settings.max_step >= 1e-6 && settings.max_step <= kMaxIntegrationStep))
    throw InputError("max_step must be in [1e-6, " + detail::format_g(kMaxIntegrationStep, 10) + "] m, got " +
                     detail::format_g(settings.max_step, 10));
  if (!(settings.max_turn >= 1e-4 && settings.max_turn <= kMaxIntegrationTurn))
    throw InputError("max_turn must be in [1e-4, " + detail::format_g(kMaxIntegrationTurn, 10) + "] rad, got " +
                     detail::format_g(settings.max_turn, 10));
  if (settings.order != 4 && settings.order != 6)
    throw InputError("integration order must be 4 or 6, got " + std::to_string(settings.order));
  if (!(settings.tolerance == 0.0 || (settings.tolerance >= 1e-12 && settings.tolerance <= 1e-3)))
    throw InputError("integration tolerance must be 0 or in [1e-12, 1e-3] m, got " +
                     detail::format_g(settings.tolerance, 10));
  // With a tolerance: the step scale of each order that meets it (error ~ C s^p).
  // Not computed otherwise: a table is rebuilt whenever the translations change.
  double scale4 = 0.0, scale6 = 0.0;
  if (settings.tolerance > 0.0) {
    scale4 = std::pow(settings.tolerance / kToleranceErrorConstant4, 0.25);
    scale6 = std::pow(settings.tolerance / kToleranceErrorConstant6, 1.0 / 6.0);
  }
  const Robot& robot = *robot_;
  const int n = robot.num_tubes();
  breaks_.clear();
  breaks_.push_back(0.0);
  s_min_ = 0.0;
  s_max_ = -1e300;
  for (int i = 0; i < n; ++i) {
    double s = offset[i];
    breaks_.push_back(s);
    s_min_ = std::min(s_min_, s);
    for (const Section& sec : robot.tube(i).sections) {
      s += sec.length;
      breaks_.push_back(s);
    }
    if (s >= s_max_) {  // >= : the innermost tube wins a tie
      s_max_ = s;
      tip_tube_ = i;
    }
  }
  for (int k = 0; k < num_extra; ++k)
    breaks_.push_back(std::min(std::max(extra[k], s_min_), s_max_));
  std::sort(breaks_.begin(), breaks_.end());
  size_t m = 0;
  for (size_t k = 0; k < breaks_.size(); ++k)
    if (m == 0 || breaks_[k] - breaks_[m - 1] > kBreakTolerance) breaks_[m++] = breaks_[k];
  breaks_.resize(m);

  segments_.clear();
  size_t cursor[kMaxTubes] = {};  // per tube: the section of the last segment's middle
  double start[kMaxTubes] = {};   // and where it starts, from the tube's proximal end
  for (size_t k = 0; k + 1 < breaks_.size(); ++k) {
    const double a = breaks_[k], b = breaks_[k + 1];
    if (b > s_max_ + kBreakTolerance) break;
    // Built in place: a Segment is a few hundred bytes, and a batch of tip solves
    // rebuilds a table per configuration.
    segments_.emplace_back();
    Segment& seg = segments_.back();
    seg.s0 = a;
    seg.s1 = b;
    seg.bending = a >= -kBreakTolerance;
    const double mid = 0.5 * (a + b);
    double ksum = 0.0;
    int num_curved = 0, last_curved = -1;
    for (int i = 0; i < n; ++i) {
      const double x = mid - offset[i];
      if (x < 0.0) continue;
      // The segments run up the tube, so its section here is at or after the
      // last one found: the table costs time linear in the sections.
      const std::vector<Section>& secs = robot.tube(i).sections;
      size_t& j = cursor[i];
      while (j < secs.size() && x >= start[i] + secs[j].length) start[i] += secs[j++].length;
      if (j == secs.size()) continue;
      const Section* found = &secs[j];
      const int c = seg.count++;
      seg.tube[c] = i;
      seg.section[c] = found;
      seg.inv_kz[c] = 1.0 / found->torsional_stiffness;
      seg.kk[c] = seg.bending ? found->bending_stiffness * found->curvature : 0.0;
      ksum += found->bending_stiffness;
      if (seg.kk[c] != 0.0) {
        ++num_curved;
        last_curved = i;
      }
    }
    double coupling = 0.0;  // sum_j |k_xy,j kappa_j| / K: the scale of u_b
    for (int c = 0; c < seg.count; ++c) {
      seg.kk_over_K[c] = seg.kk[c] / ksum;
      coupling += std::fabs(seg.kk_over_K[c]);
    }
    if (seg.bending && num_curved >= 2) {
      // Fastest rate in the segment: the bound on the backbone curvature |u_b|,
      // or a torsional frequency sqrt(|d(dm_i)/d theta| / k_z,i) of the
      // linearised torsion equation (largest for a soft tube in stiff ones).
      double rate = coupling;
      for (int c = 0; c < seg.count; ++c)
        rate = std::max(rate, std::sqrt(std::fabs(seg.kk[c]) * coupling * seg.inv_kz[c]));
      // The cap only guards against absurd curvatures; the bounds above rule.
      auto steps_for = [&](double max_step, double max_turn) {
        const double steps = std::max(std::ceil((b - a) / max_step), std::ceil((b - a) * rate / max_turn));
        return static_cast<int>(std::min(std::max(1.0, steps), 1e6));
      };
      if (settings.tolerance > 0.0) {
        const IntegrationSettings unit;
        const int n4 = steps_for(unit.max_step * scale4, std::min(2.0, unit.max_turn * scale4));
        const int n6 = steps_for(unit.max_step * scale6, std::min(2.0, unit.max_turn * scale6));
        seg.order = 2 * n6 < n4 ? 6 : 4;
        seg.steps = seg.order == 6 ? n6 : n4;
      } else {
        seg.order = settings.order;
        seg.steps = steps_for(settings.max_step, settings.max_turn);
      }
    } else {
      seg.steps = 0;
      seg.curved = num_curved == 1 ? last_curved : -1;
    }
  }

  // Distal and proximal ends from presence in neighbouring segments.
  auto mask = [](const Segment& s) {
    std::uint32_t bits = 0;
    for (int c = 0; c < s.count; ++c) bits |= 1u << s.tube[c];
    return bits;
  };
  const size_t ns = segments_.size();
  for (size_t k = 0; k < ns; ++k) {
    const std::uint32_t here = mask(segments_[k]);
    const std::uint32_t above = k + 1 < ns ? mask(segments_[k + 1]) : 0u;
    const std::uint32_t below = k > 0 ? mask(segments_[k - 1]) : 0u;
    segments_[k].distal_ends = here & ~above;
    segments_[k].proximal_ends = here & ~below;
  }
}

}  // namespace ctrkit
