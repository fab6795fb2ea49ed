// C API: the synthetic scroll phantom (segments with ground-truth sheet coordinates, the CT volume,
// the ground-truth ink image), generated in memory as `unfurl phantom` does.

#include "capi_handles.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/phantom/demo.hpp"
#include "unfurl/phantom/phantom_volume.hpp"
#include "unfurl/phantom/sheet.hpp"

using namespace unfurl;
using namespace unfurl::capi;

namespace {

const PhantomSegmentRecord& segmentAt(const unfurl_phantom& p, std::size_t index, const char* fn) {
  if (index >= p.segments.size()) {
    throw ArgumentError(std::string(fn) + ": index " + std::to_string(index) + " is not one of the phantom's " +
                        std::to_string(p.segments.size()) + " segments");
  }
  return p.segments[index];
}

}  // namespace

extern "C" {

unfurl_status_t unfurl_phantom_options_init(unfurl_phantom_options_t* options, size_t struct_size) {
  const phantom::SpiralSheetParams sheet;
  const phantom::PhantomSegmentOptions segments;
  const phantom::PhantomVolumeParams vol;
  unfurl_phantom_options_t d{};
  d.turns = sheet.turns;
  d.inner_radius = sheet.innerRadius;
  d.outer_radius = sheet.outerRadius;
  d.height = sheet.height;
  d.waviness = sheet.waviness;
  d.seed = sheet.seed;
  d.segment_width = segments.segmentWidth;
  d.overlap = segments.overlap;
  d.edge_length = segments.edgeLength;
  d.thickness = vol.thickness;
  d.ink_thickness = vol.inkThickness;
  d.noise_sigma = vol.noiseSigma;
  d.dot_size = vol.text.dotSize;
  d.voxel_size_um = vol.voxelSizeUm;
  d.text = nullptr;
  d.with_volume = 1;
  return initOptions(options, struct_size, d, "unfurl_phantom_options_init");
}

unfurl_status_t unfurl_phantom_create(unfurl_context_t* ctx, const unfurl_phantom_options_t* options,
                                      unfurl_phantom_t** out) {
  constexpr const char* fn = "unfurl_phantom_create";
  return entry(liveContext(ctx), [&] {
    notNull(out, fn, "out");
    *out = nullptr;
    const unfurl_context& c = handle<unfurl_context>(ctx, fn, "ctx");
    unfurl_phantom_options_t d{};
    unfurl_phantom_options_init(&d, sizeof d);
    const unfurl_phantom_options_t o = readOptions(options, d, fn, "options");
    const bool withVolume = flag(o.with_volume, fn, "with_volume");

    phantom::PhantomSetup setup;
    phantom::SpiralSheetParams& sheetParams = setup.sheet;
    sheetParams.turns = o.turns;
    sheetParams.innerRadius = o.inner_radius;
    sheetParams.outerRadius = o.outer_radius;
    sheetParams.height = o.height;
    sheetParams.waviness = o.waviness;
    sheetParams.seed = o.seed;
    phantom::PhantomSegmentOptions& segmentOptions = setup.segments;
    segmentOptions.segmentWidth = o.segment_width;
    segmentOptions.overlap = o.overlap;
    segmentOptions.edgeLength = o.edge_length;
    phantom::PhantomVolumeParams& v = setup.volumeParams;
    v.thickness = o.thickness;
    v.inkThickness = o.ink_thickness;
    v.noiseSigma = o.noise_sigma;
    v.text.dotSize = o.dot_size;
    if (o.text != nullptr) v.text.text = o.text;
    v.voxelSizeUm = o.voxel_size_um;
    phantom::placeInIndexSpace(setup);  // as `unfurl phantom` places it

    auto h = std::make_unique<unfurl_phantom>(ContextRef(ctx));
    const Progress progress = progressOf(c.callbacks());
    c.run([&] {
      progress.report(0.0, "phantom geometry");
      const phantom::SpiralSheet sheet(sheetParams);
      for (phantom::PhantomSegment& s : phantom::makePhantomSegments(sheet, segmentOptions)) {
        h->segments.push_back(
            {s.name, std::make_shared<const segment::Mesh>(std::move(s.mesh)), std::move(s.sheetCoords)});
      }
      h->sheetLength = sheet.length();
      h->sheetHeight = sheetParams.height;
      h->wrapSpacing = sheet.wrapSpacing();
      h->inkOffset = v.thickness / 2.0 + v.inkThickness / 2.0;
      if (withVolume) {
        phantom::PhantomVolume phantom = phantom::makePhantomVolume(v, progress.sub(0.1, 1.0));
        h->volume = std::move(phantom.volume);
        h->ink = std::move(phantom.inkImage);
      }
      progress.report(1.0, "phantom done");
    });
    giveOut(out, std::move(h));
  });
}

void unfurl_phantom_retain(unfurl_phantom_t* phantom) {
  if (phantom != nullptr && phantom->kind == Kind::Phantom) retainObject(phantom);
}
void unfurl_phantom_release(unfurl_phantom_t* phantom) {
  if (phantom != nullptr && phantom->kind == Kind::Phantom) releaseObject(phantom);
}

unfurl_status_t unfurl_phantom_get_info(const unfurl_phantom_t* phantom, unfurl_phantom_info_t* info) {
  constexpr const char* fn = "unfurl_phantom_get_info";
  return entry(contextOf(phantom), [&] {
    const unfurl_phantom& p = handle(phantom, fn, "phantom");
    unfurl_phantom_info_t i{};
    i.segments = p.segments.size();
    i.sheet_length = p.sheetLength;
    i.sheet_height = p.sheetHeight;
    i.wrap_spacing = p.wrapSpacing;
    i.ink_offset = p.inkOffset;
    i.has_volume = p.volume ? 1 : 0;
    i.ink_width = p.ink.width();
    i.ink_height = p.ink.height();
    writeResult(info, i, fn, "info");
  });
}

unfurl_status_t unfurl_phantom_get_segment(const unfurl_phantom_t* phantom, size_t index, unfurl_mesh_t** mesh,
                                           const char** name) {
  constexpr const char* fn = "unfurl_phantom_get_segment";
  return entry(contextOf(phantom), [&] {
    if (mesh != nullptr) *mesh = nullptr;
    const unfurl_phantom& p = handle(phantom, fn, "phantom");
    if (mesh == nullptr && name == nullptr) throw ArgumentError(std::string(fn) + ": mesh and name are both NULL");
    const PhantomSegmentRecord& s = segmentAt(p, index, fn);
    if (name != nullptr) *name = s.name.c_str();
    if (mesh != nullptr) giveOut(mesh, newMesh(p.ctx.get(), s.mesh));
  });
}

unfurl_status_t unfurl_phantom_get_sheet_coords(const unfurl_phantom_t* phantom, size_t index, const double** coords,
                                                size_t* count) {
  constexpr const char* fn = "unfurl_phantom_get_sheet_coords";
  return entry(contextOf(phantom), [&] {
    const unfurl_phantom& p = handle(phantom, fn, "phantom");
    notNull(coords, fn, "coords");
    notNull(count, fn, "count");
    const PhantomSegmentRecord& s = segmentAt(p, index, fn);
    *coords = s.sheetCoords.empty() ? nullptr : &s.sheetCoords.front().x;
    *count = s.sheetCoords.size();
  });
}

unfurl_status_t unfurl_phantom_get_volume(const unfurl_phantom_t* phantom, unfurl_volume_t** volume) {
  constexpr const char* fn = "unfurl_phantom_get_volume";
  return entry(contextOf(phantom), [&] {
    notNull(volume, fn, "volume");
    *volume = nullptr;
    const unfurl_phantom& p = handle(phantom, fn, "phantom");
    if (!p.volume) throw ArgumentError(std::string(fn) + ": the phantom was made with with_volume = 0");
    giveOut(volume, newVolume(p.ctx.get(), *p.volume));
  });
}

unfurl_status_t unfurl_phantom_get_ink_image(const unfurl_phantom_t* phantom, const uint8_t** pixels, int32_t* width,
                                             int32_t* height) {
  constexpr const char* fn = "unfurl_phantom_get_ink_image";
  return entry(contextOf(phantom), [&] {
    const unfurl_phantom& p = handle(phantom, fn, "phantom");
    notNull(pixels, fn, "pixels");
    if (!p.volume) throw ArgumentError(std::string(fn) + ": the phantom was made with with_volume = 0");
    *pixels = p.ink.data();
    if (width != nullptr) *width = p.ink.width();
    if (height != nullptr) *height = p.ink.height();
  });
}

}  // extern "C"
