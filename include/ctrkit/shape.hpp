// The backbone as frames at chosen arc lengths (for plots and the 3D view).
#pragma once

#include <vector>

#include "ctrkit/forward_kinematics.hpp"

namespace ctrkit {

/// The backbone at one arc length s, in the base frame.
struct BackboneFrame {
  double s = 0.0;
  /// Bishop (non-twisting) frame of the centreline; z is the tangent.
  Transform frame;
  /// Angle of each tube present at s about the tangent, from the frame's x axis.
  double theta[kMaxTubes] = {};
  /// Bit i set when tube i is present at s.
  unsigned present = 0;
};

/// Frames at arc lengths `s` (each in [0, s_max]; throws InputError
/// otherwise) for the configuration `fk` solved last. The integration is rerun
/// with breaks at the requested arc lengths, so the frames are exact samples of
/// the model, not interpolations.
std::vector<BackboneFrame> backbone_shape(const ForwardKinematics& fk, const double* q,
                                          const std::vector<double>& s);

}  // namespace ctrkit
