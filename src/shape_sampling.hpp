// Sampling the backbone at requested arc lengths: shared by the unloaded
// (backbone_shape) and the loaded (LoadedForwardKinematics::shape) solvers, whose
// shaped passes both report through ShapeRecorder. Private to the library.
#pragma once

#include <vector>

#include "ctrkit/robot.hpp"
#include "ctrkit/shape.hpp"
#include "ctrkit/tip_ivp.hpp"

namespace ctrkit::detail {

/// The requested arc lengths, each checked to lie in [0, s_max] (within rounding
/// of the ends, e.g. a tip length summed in another order, which is clamped onto
/// the end); throws InputError naming the value otherwise.
std::vector<double> shape_arc_lengths(const std::vector<double>& s, double s_max);

/// Collects the backbone at every segment boundary of a shaped pass, then turns
/// the records into frames at the requested arc lengths (which were breaks of the
/// pass, merged within 1e-12 m: each takes the nearest record).
class ShapeCollector final : public ShapeRecorder {
 public:
  explicit ShapeCollector(int num_tubes) : n_(num_tubes) {}
  void record(double s, const Transform& G, const double* theta) override;

  /// Frame at each arc length v of `at`: left * G(v)^-1 * right, with tube i
  /// present on [offsets[i], offsets[i] + length_i] and its angle shifted by
  /// `theta_shift`.
  std::vector<BackboneFrame> frames(const Robot& robot, const double* offsets,
                                    const std::vector<double>& at, const Transform& left,
                                    const Transform& right, double theta_shift) const;

 private:
  struct Record {
    double s;
    Transform G;
    double theta[kMaxTubes];
  };
  int n_;
  std::vector<Record> records_;
};

}  // namespace ctrkit::detail
