// The long-term pieces of the tracker that are plain geometry or bookkeeping, kept apart from the
// control flow so that they can be tested on hand-made cases (SPEC section 4, MPBTrack):
//   - block search geometry: an enlarged search area split into n x n blocks, each searched with
//     a window of the model's size centred on its block, and the mapping of a block's response
//     peak back to frame coordinates;
//   - the size change ratio (SCR) and the tracking score (TS) of the status recognizer;
//   - the dynamic-template rule: how many templates to use for a given APCE (a sigmoid that
//     falls as APCE rises) and which ones (the initial template plus the best-scoring template of
//     each of N-1 equal segments of the memory, never the newest one).
#ifndef WINGMAN_SERVICE_TRACKER_LONGTERM_H_
#define WINGMAN_SERVICE_TRACKER_LONGTERM_H_

#include <vector>

#include <opencv2/core.hpp>

#include "absl/types/span.h"

namespace wingman::longterm {

// One block of a block search: the window searched (frame px, the model's window size, centred
// on the block) and the block's cell of the search area.
struct Block {
  cv::Point2f center;  // block center, frame px
  cv::Size2f window;   // search window size, frame px (the model's window at the current scale)
  int row = 0;         // block row and column in the grid, 0-based from the top-left
  int col = 0;
};

// The n x n blocks of a search area of size `area` centred on `area_center` (frame px), in
// row-major order: block (r, c) is centred at area top-left + ((c + 0.5) a_w / n,
// (r + 0.5) a_h / n), each searched with a window of size `window`. Empty for n < 1.
// With `cells` (the model's grid over the window), the block spacing a / n is rounded to whole
// cells of the window (window / cells), keeping the middle of the grid on area_center: the
// blocks then lie on one cell grid and the backend computes their features once, from one patch
// covering them all (kernels/window_groups.h). The spacing moves by at most half a cell.
std::vector<Block> BlockGrid(cv::Point2f area_center, cv::Size2f area, int n, cv::Size2f window,
                             cv::Size cells = {});

// Where a response peak found in a block lies in the frame: the block center plus the peak's
// shift (in cells of a `cells` grid covering the block's window), converted to frame px.
cv::Point2f BlockPeakToFrame(const Block& block, cv::Size cells, cv::Point2f shift_cells);

// The n scale factors of a multi-scale re-detection search, smallest first: step^(k - (n - 1) / 2)
// for k = 0..n-1 (1 is among them for odd n). {1} for n < 2 or step <= 1.
std::vector<float> ScaleFactors(int n, float step);

// Blocks per side of an n x n grid searched at `factor` x the window size: ceil(n / factor) for
// factor < 1 (smaller windows, more of them over the same area: the same coverage), otherwise
// max(1, ceil(n / factor)) (larger windows, fewer), capped at `max_n`.
int GridForScale(int n, float factor, int max_n);

// A center moved so that a window of size `w` centred on it lies inside the frame (centred on
// the frame along an axis where the window is larger than the frame).
cv::Point2f InsideFrame(cv::Point2f c, cv::Size2f w, cv::Size frame);

// One block search of a loss (TrackerOptions, "Block search"; SPEC section 2).
struct BlockSearchSpec {
  cv::Point2f center;          // the area's center, frame px (moved inside the frame)
  cv::Size2f area;             // the first search's area, frame px
  int grid = 3;                // the first search's blocks a side
  float growth = 1.f;          // area growth per repetition
  int max_grid = 8;            // the grown grid's largest side (a larger `grid` stays)
  cv::Size2f window;           // the search window at the current size, frame px
  cv::Size cells;              // the model's cells over the window (spacing in whole cells)
  std::vector<float> factors{1.f};  // re-detection sizes (ScaleFactors)
};

// The blocks of the `repetition`-th (0-based) search: the area grown by growth^repetition on
// each axis, each axis capped at the frame (never below the first area), the grid side grown by
// the larger axis ratio (rounded up) up to max(grid, max_grid); then, at every factor (the one
// nearest 1 first, the others in order), a BlockGrid of GridForScale(grid, factor, max(grid, max_grid)) blocks a
// side with windows of factor x `window`, over the same area centred at InsideFrame(center).
std::vector<Block> BlockSearch(const BlockSearchSpec& spec, int repetition, cv::Size frame);

// The area that search covers, frame px: the grown area, centred at InsideFrame(center).
cv::Rect2f SearchArea(const BlockSearchSpec& spec, int repetition, cv::Size frame);

// Size change ratio (MPBTrack): the mean of the latter half of `sizes` (the stored sizes of good
// frames, oldest first, e.g. sqrt of the box area) divided by `current`. 1 when fewer than two
// sizes are stored or current <= 0.
float SizeChangeRatio(absl::Span<const float> sizes, float current);

// True when `scr` lies outside the band [1 / band, band] (a sudden size change).
bool ScrOutsideBand(float scr, float band);

// Tracking score (MPBTrack's TS, for a correlation filter): the peak relative to the target's
// usual peak (clamped to [0, 1]), times the scale/aspect change penalty
// p = exp(-k (max(r/r', r'/r) max(s/s', s'/s) - 1)) (r aspect ratios, s sqrt areas, primes the
// previous frame's; 1 for no change), blended with a cosine window of the displacement:
// TS = (1 - w) peak_rel p + w hann(d_x) hann(d_y), d = displacement / window size, hann(d) =
// 0.5 (1 + cos(2 pi d)) for |d| <= 0.5, else 0.
float TrackingScore(float peak, float usual_peak, cv::Size2f size, cv::Size2f previous_size,
                    cv::Point2f displacement, cv::Size2f window, float penalty_k,
                    float window_weight);

// Number of templates to use (MPBTrack's dynamic templates): 1 + round((max_used - 1) s) with the
// falling sigmoid s = 1 / (1 + exp(slope (apce_ratio - center))), apce_ratio = APCE / its running
// mean. max_used >= 1.
int TemplateCount(float apce_ratio, int max_used, float center, float slope);

// Which templates to use: `scores` are the tracking scores of the memory's templates, oldest
// first; index 0 is the initial template. Returns `count` indices (fewer when the memory is
// smaller): 0, then the best-scoring index of each of count - 1 equal segments of indices
// 1 .. size - 2 (the newest template, size - 1, is never chosen). Ties go to the newer index.
std::vector<int> SelectTemplates(absl::Span<const float> scores, int count);

}  // namespace wingman::longterm

#endif  // WINGMAN_SERVICE_TRACKER_LONGTERM_H_
