// Consumer of an installed unfurl's C++ library: diagnoses a grid mesh and flattens it.
#include <cstdio>

#include "unfurl/flatten/flatten.hpp"
#include "unfurl/segment/diagnostics.hpp"

int main() {
  unfurl::segment::Mesh mesh;
  for (int j = 0; j <= 3; ++j)
    for (int i = 0; i <= 4; ++i) mesh.positions.push_back({double(i), double(j), 0.0});
  for (std::uint32_t j = 0; j < 3; ++j) {
    for (std::uint32_t i = 0; i < 4; ++i) {
      const std::uint32_t a = j * 5 + i;
      mesh.faces.push_back({a, a + 1, a + 6});
      mesh.faces.push_back({a, a + 6, a + 5});
    }
  }
  const unfurl::segment::MeshDiagnostics d = unfurl::segment::diagnose(mesh);
  unfurl::flatten::FlattenOptions options;
  options.method = unfurl::flatten::Method::Lscm;
  const unfurl::flatten::FlattenResult r = unfurl::flatten::flatten(mesh, options);
  std::printf("%s, flattened %.3f x %.3f\n", unfurl::segment::verdictName(d.verdict), r.map.max.x - r.map.min.x,
              r.map.max.y - r.map.min.y);
  return d.verdict == unfurl::segment::Verdict::Disk ? 0 : 1;
}
