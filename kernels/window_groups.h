// Windows of one batch that can share their features: equally sized windows of one model whose
// centres lie on a common grid of whole feature cells (the blocks of a block search). Such a
// group samples one patch covering all of them, computes its fHOG map once, and each window takes
// its cells from that map. fHOG needs a one-cell ring around a window for its normalization
// (kernels/cpu/fhog_cpu.h), so a window's cells cut from the larger map see exactly the pixels
// they see in the window's own patch: the features are the same, up to the float rounding of
// the sampling positions. Where the blocks overlap (3x3 blocks over 2x the window: 5.4 windows of
// pixels instead of 9; 5x5 over 3x: 11.6 instead of 25) the feature work shrinks accordingly.
#ifndef WINGMAN_KERNELS_WINDOW_GROUPS_H_
#define WINGMAN_KERNELS_WINDOW_GROUPS_H_

#include <vector>

#include "kernels/backend.h"

namespace wingman::kernels {

struct WindowGroup {
  std::vector<int> members;            // indices into the windows given, ascending
  std::vector<Point> first_cell;       // per member: its top-left cell in the union's grid
  Window union_window;                 // covers every member (frame pixels)
  Size union_cells;                    // the union's grid; a member is `cells` of it
};

// Partitions `windows` (all of one model, whose windows map to a grid of `cells`) into
// groups: a window joins the first group whose first window has the same size and a centre
// offset within `tolerance_cells` of whole cells in both axes, whose extent the window overlaps,
// and whose union stays no larger than `max_union_cells` per side. A group of one is a window on
// its own
// (union_window = the window). Groups whose union holds as many cells as its members
// together (no overlap) are split into single windows: sharing would only cost memory.
std::vector<WindowGroup> GroupAlignedWindows(const std::vector<Window>& windows, Size cells,
                                             int max_union_cells = 512,
                                             float tolerance_cells = 1e-3f);

// GroupAlignedWindows for each model of a batch: `keys[i]` names window i's model and `cells[i]`
// its grid. Members and the groups' order refer to the whole batch (indices into `windows`).
std::vector<WindowGroup> GroupAlignedWindowsPerModel(const std::vector<Window>& windows,
                                                     const std::vector<int>& keys,
                                                     const std::vector<Size>& cells);

// Whether two windows give the same sample, features and spectra: the same window mapped to the
// same grid of cells of the same size (hence the same cosine window too).
bool SameSample(const Window& a, Size cells_a, int cell_size_a, const Window& b, Size cells_b,
                int cell_size_b);

}  // namespace wingman::kernels

#endif  // WINGMAN_KERNELS_WINDOW_GROUPS_H_
