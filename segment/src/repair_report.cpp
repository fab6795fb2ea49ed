// RepairResult's report: changed(), describe() and the names of the cut reasons.

#include <cstdio>
#include <string>
#include <vector>

#include "unfurl/segment/repair.hpp"

namespace unfurl::segment {

namespace {

std::string firstIndices(const std::vector<std::uint32_t>& list, std::size_t shown = 8) {
  std::string s;
  for (std::size_t i = 0; i < list.size() && i < shown; ++i) s += (i ? ", " : "") + std::to_string(list[i]);
  if (list.size() > shown) s += ", ...";
  return s;
}

std::string plural(std::size_t count, const char* word, const char* many = nullptr) {
  return std::to_string(count) + " " + (count == 1 ? word : many ? many : (std::string(word) + "s").c_str());
}

}  // namespace

const char* cutReasonName(CutReason reason) noexcept {
  switch (reason) {
    case CutReason::NonOrientable: return "non_orientable";
    case CutReason::Closed: return "closed";
    case CutReason::Handles: return "handles";
    case CutReason::NearlyClosed: return "nearly_closed";
  }
  return "unknown";
}

bool RepairResult::changed() const noexcept {
  return !droppedDegenerateFaces.empty() || !droppedDuplicateFaces.empty() || !droppedNonManifoldFaces.empty() ||
         !flippedFaces.empty() || !splitVertices.empty() || !cuts.empty() || addedVertices > 0;
}

std::vector<std::string> RepairResult::describe() const {
  std::vector<std::string> lines;
  if (!droppedDegenerateFaces.empty()) {
    lines.push_back("repair: dropped " + plural(droppedDegenerateFaces.size(), "degenerate face") + " (input faces " +
                    firstIndices(droppedDegenerateFaces) + ")");
  }
  if (!droppedDuplicateFaces.empty()) {
    lines.push_back("repair: dropped " + plural(droppedDuplicateFaces.size(), "duplicate face") + " (input faces " +
                    firstIndices(droppedDuplicateFaces) + ")");
  }
  if (!droppedNonManifoldFaces.empty()) {
    lines.push_back("repair: dropped " + plural(droppedNonManifoldFaces.size(), "face") + " to make " +
                    plural(nonManifoldEdges, "non-manifold edge") + " manifold (input faces " +
                    firstIndices(droppedNonManifoldFaces) + ")");
  }
  if (!splitVertices.empty()) {
    std::vector<std::uint32_t> ids;
    std::size_t copies = 0;
    for (const VertexSplit& s : splitVertices) {
      ids.push_back(s.vertex);
      copies += s.copies;
    }
    lines.push_back("repair: split " + plural(splitVertices.size(), "non-manifold vertex", "non-manifold vertices") +
                    " into separate fans (+" + plural(copies, "vertex copy", "vertex copies") + "; input vertices " +
                    firstIndices(ids) + ")");
  }
  if (!flippedFaces.empty()) {
    lines.push_back("repair: reoriented " + plural(flippedFaces.size(), "face") + " (input faces " +
                    firstIndices(flippedFaces) + ")");
  }
  for (const RepairCut& c : cuts) {
    std::vector<std::uint32_t> ids;
    for (const auto& e : c.edges) {
      ids.push_back(e[0]);
      ids.push_back(e[1]);
    }
    char text[160];
    const char* what = c.reason == CutReason::NonOrientable  ? "a non-orientable patch"
                       : c.reason == CutReason::Closed       ? "a closed component"
                       : c.reason == CutReason::NearlyClosed ? "a nearly closed component"
                                                             : "a component with handles";
    std::snprintf(text, sizeof text, "repair: cut %s%s open along %s (length %.4g; edges between input vertices ", what,
                  c.reason == CutReason::Handles ? (" (genus " + std::to_string(c.genus) + ")").c_str() : "",
                  plural(c.edges.size(), "edge").c_str(), c.length);
    lines.push_back(text + firstIndices(ids) + ")");
  }
  if (addedVertices > 0) {
    lines.push_back("repair: " + plural(addedVertices, "vertex", "vertices") + " added in all; " +
                    plural(components, "chart") + " to flatten");
  }
  return lines;
}

}  // namespace unfurl::segment
