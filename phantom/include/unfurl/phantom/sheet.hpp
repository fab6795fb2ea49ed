#pragma once
// Geometry of the synthetic scroll phantom: the mid-surface of a rolled sheet (an Archimedean
// spiral of N turns with a small deterministic radial waviness, extruded along z) and its cut into
// overlapping rectangular segments with ground-truth sheet coordinates at every vertex.
//
// Sheet coordinates: s = arc length along the spiral from its inner end (voxels), h = height above
// the sheet's bottom edge (voxels). The surface is a generalized cylinder, hence developable: the
// map (s, h) → 3D is an isometry, and every grid quad of a segment mesh is a planar rectangle.
// The later phantom volume is built around this same geometry.

#include <cstdint>
#include <string>
#include <vector>

#include "unfurl/core/math.hpp"
#include "unfurl/segment/mesh.hpp"

namespace unfurl::phantom {

struct SpiralSheetParams {
  double turns = 3.0;               ///< number of turns of the spiral
  double innerRadius = 40.0;        ///< radius at the inner end (voxels)
  double outerRadius = 180.0;       ///< radius at the outer end (voxels)
  double height = 200.0;            ///< extent along z (voxels)
  Vec3d center{200.0, 200.0, 8.0};  ///< spiral axis (x, y) and z of the bottom edge
  /// Peak amplitude of the radial waviness (voxels); 0 gives a pure Archimedean spiral. Must be
  /// below a quarter of the wrap spacing so neighbouring wraps never touch.
  double waviness = 1.5;
  int wavinessHarmonics = 3;  ///< number of sinusoids summed for the waviness
  /// Amplitude (voxels) of bumps along the sheet normal, sin(2π s/λ)·sin(2π h/λ): 0 keeps the
  /// sheet developable; > 0 makes it doubly curved like a real, cockled sheet (the sheet
  /// coordinates then no longer form an isometry: they are the parameters of the bumps).
  double bumpAmplitude = 0.0;
  double bumpWavelength = 60.0;  ///< λ of the bumps (voxels)
  std::uint64_t seed = 1;        ///< phases and frequencies of the waviness
};

/// Where a point lies relative to the sheet (SpiralSheet::locate).
///
/// The sheet is the extrusion along z of a planar curve (the wavy spiral), so the closest point of
/// the un-bumped mid-surface is found in the (x, y) plane: s is the arc length of the curve point
/// closest to (p.x, p.y), h = p.z − center.z (not clamped: h < 0 or h > height lie beyond the bottom
/// or top edge) and offset the signed distance along normal(s), positive on the recto (away from the
/// axis).
///
/// With bumps (bumpAmplitude > 0) the offset is measured from the bumped surface along the flat
/// sheet's normal: offset = (flat offset) − bump(s, h), so that p = point(s, h) + offset · normal(s)
/// still holds exactly. This is the closest-point offset to first order in the bump slope: the
/// bumped surface's normal tilts by at most α with tan α = 2π · bumpAmplitude / bumpWavelength, and
/// the Euclidean distance to the bumped surface is |offset| · cos α (≥ 0.978 |offset| for the
/// bench's amplitude 2, wavelength 60) up to curvature terms; (s, h) are the bump's parameters.
struct SheetLocation {
  double s = 0.0;       ///< arc length of the closest curve point, in [0, length()]
  double h = 0.0;       ///< height above the bottom edge: p.z − center.z
  double offset = 0.0;  ///< signed offset along normal(s) from the mid-surface (+ = recto side)
  int wrap = 0;         ///< turn the closest point lies on: floor(θ / 2π), 0 = innermost
  /// Distance of p past the end of the sheet along the curve's tangent at that end (0 when the
  /// closest point lies strictly inside (0, length())): the sheet's extent along s is
  /// [0, length()] and a point with beyond > 0 lies outside it by that much.
  double beyond = 0.0;
};

/// The analytic sheet. Stateful only for its arc-length table (built once in the constructor).
/// Thread safety: const member functions are safe to call from several threads.
class SpiralSheet {
public:
  /// \throw InvalidInputError for non-positive or inconsistent parameters.
  explicit SpiralSheet(const SpiralSheetParams& params);

  const SpiralSheetParams& params() const noexcept { return m_params; }
  /// Total arc length (voxels).
  double length() const noexcept { return m_length; }
  /// Distance between consecutive wraps of the pure spiral (voxels).
  double wrapSpacing() const noexcept;

  /// Spiral angle at arc length s ∈ [0, length()] (clamped).
  double angleAt(double s) const;
  /// Radius of the spiral at angle θ (including waviness).
  double radiusAtAngle(double theta) const;
  /// 3D point at sheet coordinates (s, h).
  Vec3d point(double s, double h) const;
  /// Offset along the normal at (s, h) from the bumps (0 without bumps).
  double bump(double s, double h) const;
  /// Unit normal at arc length s (horizontal, pointing away from the axis side: the recto).
  Vec3d normal(double s) const;
  /// Largest spiral angle (2π · turns), the angle of the outer end.
  double maxAngle() const noexcept { return m_thetaMax; }
  /// Arc length from the inner end to angle θ (clamped to [0, maxAngle()]): the arc-length table
  /// plus 5-point Gauss-Legendre inside the table interval; the inverse of angleAt.
  double arcLengthAtAngle(double theta) const;

  /// The sheet coordinates of the point of the mid-surface closest to p (nearest wrap) and the
  /// signed offset of p from it: without bumps, p = point(s, h) + offset · normal(s) exactly (when
  /// the closest point lies inside the sheet's length). See SheetLocation for the bumped sheet
  /// and the points beyond the ends.
  ///
  /// Cost: one atan2, Newton steps on two candidate wraps (plus a coarse scan of the first turn
  /// for points inside the innermost wrap), one arc-length evaluation: 1–2 µs. The result depends
  /// on p.z only through h and the bump, so callers that scan a box can locate each (x, y) column
  /// once. \throw InvalidInputError for a non-finite point.
  SheetLocation locate(const Vec3d& p) const;

private:
  double speed(double theta) const;  // |dP/dθ|
  struct Radius {
    double r, dr, ddr;  // r(θ) and its first two derivatives
  };
  Radius radiusDerivatives(double theta) const;
  Vec3d curvePoint(double theta) const;

  SpiralSheetParams m_params;
  double m_thetaMax = 0.0;
  double m_pitch = 0.0;  // dr/dθ of the pure spiral
  std::vector<double> m_amplitudes, m_frequencies, m_phases;
  std::vector<double> m_tableS;  // arc length at θ = i · m_dTheta
  double m_dTheta = 0.0;
  double m_length = 0.0;
};

/// A grid mesh of the sheet over [s0, s1] × [h0, h1] with `columns` × `rows` vertices (≥ 2 each).
/// Vertex k sits at column k % columns, row k / columns; faces are counter-clockwise seen from
/// the recto (normals point along SpiralSheet::normal). `sheetCoords` (if given) receives (s, h)
/// of every vertex.
segment::Mesh makeSheetMesh(const SpiralSheet& sheet, double s0, double s1, double h0, double h1, int columns, int rows,
                            std::vector<Vec2d>* sheetCoords = nullptr);

struct PhantomSegmentOptions {
  double segmentWidth = 360.0;  ///< arc length covered by one segment (voxels)
  double overlap = 60.0;        ///< arc length shared by neighbouring segments (voxels)
  double marginTop = 8.0;       ///< height left out at the top and bottom edges (voxels)
  double marginBottom = 8.0;
  double edgeLength = 2.0;  ///< target grid spacing (voxels)
};

struct PhantomSegment {
  std::string name;  ///< "segment_00", ...
  segment::Mesh mesh;
  std::vector<Vec2d> sheetCoords;  ///< ground truth (s, h) per vertex
  double s0 = 0, s1 = 0, h0 = 0, h1 = 0;
  int columns = 0, rows = 0;
};

/// Cuts the sheet into overlapping segments along s. Deterministic.
/// \throw InvalidInputError if overlap ≥ segmentWidth or the margins leave no height.
std::vector<PhantomSegment> makePhantomSegments(const SpiralSheet& sheet, const PhantomSegmentOptions& options = {});

}  // namespace unfurl::phantom
