// Grouping of windows that can share features (window_groups.h).
#include "kernels/window_groups.h"

#include <algorithm>
#include <cmath>
#include <map>

namespace wingman::kernels {
namespace {

// The centre offset of `w` from `origin` in whole cells, if it is one within the tolerance.
bool CellOffset(const Window& origin, const Window& w, Size cells, float tolerance, Point* offset) {
  if (w.size != origin.size) return false;
  // Frame pixels per cell along each axis.
  const double cell_x = static_cast<double>(origin.size.width) / cells.width;
  const double cell_y = static_cast<double>(origin.size.height) / cells.height;
  const double dx = (static_cast<double>(w.center.x) - origin.center.x) / cell_x;
  const double dy = (static_cast<double>(w.center.y) - origin.center.y) / cell_y;
  const double rx = std::round(dx), ry = std::round(dy);
  if (std::abs(dx - rx) > tolerance || std::abs(dy - ry) > tolerance) return false;
  *offset = {static_cast<int>(rx), static_cast<int>(ry)};
  return true;
}

struct Building {
  std::vector<int> members;
  std::vector<Point> offsets;  // from the first member's cells
  Point min{0, 0}, max{0, 0};
};

}  // namespace

std::vector<WindowGroup> GroupAlignedWindows(const std::vector<Window>& windows, Size cells,
                                             int max_union_cells, float tolerance_cells) {
  std::vector<Building> building;
  for (int i = 0; i < static_cast<int>(windows.size()); ++i) {
    bool joined = false;
    for (Building& g : building) {
      Point o;
      if (!CellOffset(windows[g.members[0]], windows[i], cells, tolerance_cells, &o)) {
        continue;
      }
      const Point lo(std::min(g.min.x, o.x), std::min(g.min.y, o.y));
      const Point hi(std::max(g.max.x, o.x), std::max(g.max.y, o.y));
      // Join only within the size bound and where the window overlaps the union's extent.
      const Rect window_cells(o, cells);
      const Rect union_cells(g.min, cells + Size(g.max.x - g.min.x, g.max.y - g.min.y));
      if (cells.width + hi.x - lo.x > max_union_cells ||
          cells.height + hi.y - lo.y > max_union_cells ||
          (window_cells & union_cells).empty()) {
        continue;
      }
      g.members.push_back(i);
      g.offsets.push_back(o);
      g.min = lo;
      g.max = hi;
      joined = true;
      break;
    }
    if (!joined) building.push_back({{i}, {{0, 0}}, {0, 0}, {0, 0}});
  }
  std::vector<WindowGroup> out;
  const auto single = [&](int i) {
    WindowGroup g;
    g.members = {i};
    g.first_cell = {{0, 0}};
    g.union_window = windows[i];
    g.union_cells = cells;
    out.push_back(std::move(g));
  };
  for (const Building& b : building) {
    const Size union_cells(cells.width + b.max.x - b.min.x, cells.height + b.max.y - b.min.y);
    if (b.members.size() < 2 ||
        static_cast<double>(union_cells.area()) >=
            static_cast<double>(cells.area()) * static_cast<double>(b.members.size())) {
      for (int i : b.members) single(i);
      continue;
    }
    const Window& first = windows[b.members[0]];
    const float cell_x = first.size.width / static_cast<float>(cells.width);
    const float cell_y = first.size.height / static_cast<float>(cells.height);
    WindowGroup g;
    g.members = b.members;
    for (const Point& o : b.offsets) g.first_cell.push_back(o - b.min);
    g.union_cells = union_cells;
    g.union_window.center = {first.center.x + 0.5f * static_cast<float>(b.min.x + b.max.x) * cell_x,
                             first.center.y + 0.5f * static_cast<float>(b.min.y + b.max.y) * cell_y};
    g.union_window.size = {cell_x * static_cast<float>(union_cells.width),
                           cell_y * static_cast<float>(union_cells.height)};
    out.push_back(std::move(g));
  }
  // Keep the batch's order by first member (results are written by index anyway).
  std::sort(out.begin(), out.end(),
            [](const WindowGroup& a, const WindowGroup& b) { return a.members[0] < b.members[0]; });
  return out;
}

std::vector<WindowGroup> GroupAlignedWindowsPerModel(const std::vector<Window>& windows,
                                                     const std::vector<int>& keys,
                                                     const std::vector<Size>& cells) {
  std::map<int, std::vector<int>> by_key;
  for (int i = 0; i < static_cast<int>(windows.size()); ++i) by_key[keys[i]].push_back(i);
  std::vector<WindowGroup> out;
  for (const auto& [key, indices] : by_key) {
    std::vector<Window> mine;
    for (int i : indices) mine.push_back(windows[i]);
    for (WindowGroup& g : GroupAlignedWindows(mine, cells[indices[0]])) {
      for (int& m : g.members) m = indices[m];
      out.push_back(std::move(g));
    }
  }
  std::sort(out.begin(), out.end(),
            [](const WindowGroup& a, const WindowGroup& b) { return a.members[0] < b.members[0]; });
  return out;
}

bool SameSample(const Window& a, Size cells_a, int cell_size_a, const Window& b, Size cells_b,
                int cell_size_b) {
  return a.center == b.center && a.size == b.size && cells_a == cells_b &&
         cell_size_a == cell_size_b;
}

}  // namespace wingman::kernels
