// Reference fHOG for tests (see fhog_reference.cc).
#ifndef WINGMAN_TESTS_KERNELS_FHOG_REFERENCE_H_
#define WINGMAN_TESTS_KERNELS_FHOG_REFERENCE_H_

#include <opencv2/core.hpp>

#include "kernels/cpu/fhog_cpu.h"

namespace wingman::testing {

// Same contract as kernels::cpu::ComputeFhog (share_band_degrees in (0, 10], VoteShare; 0 gives
// voc-release5's own voting, all to the nearest orientation).
void ReferenceFhog(const cv::Mat& patch, int cell_size, kernels::cpu::FeatureMap* out,
                   double share_band_degrees = 10.0);

}  // namespace wingman::testing

#endif  // WINGMAN_TESTS_KERNELS_FHOG_REFERENCE_H_
