/* The unfurl C API from C: generate a small scroll phantom, flatten one of its segments, print the
 * distortion metrics, render its recto into a TIFF and a region of it into a buffer.
 *
 *   phantom_pipeline OUT.tif
 *
 * Exit status 0 on success; on failure the failing call's status and message are printed. */

#include <stdio.h>
#include <stdlib.h>

#include "unfurl/unfurl.h"

/* Prints the failure of `call` and jumps to the cleanup. */
#define CHECK(call)                                                                                         \
  do {                                                                                                      \
    unfurl_status_t status_ = (call);                                                                       \
    if (status_ != UNFURL_STATUS_OK) {                                                                      \
      fprintf(stderr, "%s failed: %s: %s\n", #call, unfurl_status_string(status_), unfurl_last_error(ctx)); \
      goto done;                                                                                            \
    }                                                                                                       \
  } while (0)

static int report_progress(void* user, double fraction, const char* stage) {
  int* calls = (int*)user;
  ++*calls;
  (void)fraction;
  (void)stage;
  return 1; /* keep going */
}

int main(int argc, char** argv) {
  int exit_code = 1;
  int progress_calls = 0;
  unfurl_context_t* ctx = NULL;
  unfurl_phantom_t* phantom = NULL;
  unfurl_volume_t* volume = NULL;
  unfurl_mesh_t* mesh = NULL;
  unfurl_uvmap_t* uvmap = NULL;
  float* pixels = NULL;
  int32_t major = 0, minor = 0, patch = 0;
  const char* name = NULL;
  size_t vertices = 0, faces = 0, i = 0, covered = 0;

  if (argc != 2) {
    fprintf(stderr, "usage: %s OUT.tif\n", argv[0]);
    return 2;
  }
  printf("unfurl %s (header %d.%d.%d)\n", unfurl_version(&major, &minor, &patch), UNFURL_VERSION_MAJOR,
         UNFURL_VERSION_MINOR, UNFURL_VERSION_PATCH);
  if (major != UNFURL_VERSION_MAJOR) {
    fprintf(stderr, "library major version %d, header %d\n", major, UNFURL_VERSION_MAJOR);
    return 1;
  }

  {
    unfurl_context_options_t options;
    unfurl_context_options_init(&options, sizeof options);
    options.threads = 2;
    options.progress_callback = report_progress;
    options.progress_user = &progress_calls;
    CHECK(unfurl_context_create(&options, &ctx));
  }

  /* A small phantom: one and a half turns, 80 voxels high, segments of 160 voxels. */
  {
    unfurl_phantom_options_t options;
    unfurl_phantom_info_t info;
    unfurl_phantom_options_init(&options, sizeof options);
    options.turns = 1.5;
    options.inner_radius = 30.0;
    options.outer_radius = 60.0;
    options.height = 60.0;
    options.segment_width = 160.0;
    options.overlap = 40.0;
    options.edge_length = 3.0;
    options.text = "UNFURL";
    options.dot_size = 2.0;
    CHECK(unfurl_phantom_create(ctx, &options, &phantom));
    info.struct_size = sizeof info;
    CHECK(unfurl_phantom_get_info(phantom, &info));
    printf("phantom: %llu segments, sheet %.1f x %.1f voxels, wraps %.1f apart\n", (unsigned long long)info.segments,
           info.sheet_length, info.sheet_height, info.wrap_spacing);
    CHECK(unfurl_phantom_get_volume(phantom, &volume));
    CHECK(unfurl_phantom_get_segment(phantom, 0, &mesh, &name));
  }

  {
    unfurl_volume_info_t info;
    info.struct_size = sizeof info;
    CHECK(unfurl_volume_get_info(volume, &info));
    printf("volume: %d x %d x %d voxels, %.2f um\n", info.dims[0], info.dims[1], info.dims[2], info.voxel_size_um);
  }

  CHECK(unfurl_mesh_get_counts(mesh, &vertices, &faces));
  {
    unfurl_mesh_diagnostics_t d;
    d.struct_size = sizeof d;
    CHECK(unfurl_mesh_diagnose(mesh, &d));
    printf("%s: %zu vertices, %zu faces, %s\n", name, vertices, faces, unfurl_verdict_string(d.verdict));
  }

  {
    unfurl_flatten_options_t options;
    unfurl_flatten_info_t info;
    unfurl_metrics_t m;
    unfurl_flatten_options_init(&options, sizeof options);
    options.method = UNFURL_FLATTEN_ABFPP;
    /* The defaults orient the image as the CLI does (README, "Orientation"): slice 0 at the top,
       seen looking along the normals, so the phantom's text reads upright and unmirrored. */
    options.up_axis = UNFURL_UP_NEG_Z;
    CHECK(unfurl_flatten(mesh, &options, &uvmap));
    info.struct_size = sizeof info;
    CHECK(unfurl_uvmap_get_info(uvmap, &info));
    m.struct_size = sizeof m;
    CHECK(unfurl_uvmap_compute_metrics(uvmap, &m));
    printf("flattened with %s in %d iterations (%s): %.1f x %.1f voxels\n",
           unfurl_flatten_method_string(info.used_method), info.iterations,
           info.converged ? "converged" : "not converged", info.uv_max[0] - info.uv_min[0],
           info.uv_max[1] - info.uv_min[1]);
    printf("metrics: L2 %.6f  Linf %.6f  F(M) %.3g deg^2  E(M) %.3g  flips %llu\n", m.l2, m.linf, m.f_deg, m.e,
           (unsigned long long)m.flips);
  }

  {
    unfurl_render_options_t options;
    unfurl_render_info_t info;
    unfurl_render_grid_t grid;
    unfurl_region_t region;
    size_t count = 0;
    double sum = 0.0;
    unfurl_render_options_init(&options, sizeof options);
    options.radius = 6.0;
    options.direction = 1;
    options.tile_size = 64;
    info.struct_size = sizeof info;
    CHECK(unfurl_render_to_file(volume, uvmap, &options, argv[1], &info));
    printf("rendered %s: %d x %d px, %llu covered, values %.0f .. %.0f\n", argv[1], info.width, info.height,
           (unsigned long long)info.covered_pixels, info.min_value, info.max_value);

    grid.struct_size = sizeof grid;
    CHECK(unfurl_render_get_grid(uvmap, &options, &grid));
    region.x0 = grid.width / 4;
    region.y0 = grid.height / 4;
    region.width = grid.width / 2;
    region.height = grid.height / 2;
    count = (size_t)region.width * (size_t)region.height;
    pixels = (float*)malloc(count * sizeof *pixels);
    if (pixels == NULL) goto done;
    CHECK(unfurl_render_region(volume, uvmap, &options, &region, pixels, count, NULL, &info));
    for (i = 0; i < count; ++i) {
      sum += pixels[i];
      covered += pixels[i] > 0.0f ? 1 : 0;
    }
    printf("region (%d, %d) %d x %d: %zu covered pixels, mean %.1f\n", region.x0, region.y0, region.width,
           region.height, covered, covered ? sum / (double)covered : 0.0);
  }
  printf("progress callback called %d times\n", progress_calls);
  exit_code = covered > 0 ? 0 : 1;

done:
  free(pixels);
  unfurl_uvmap_release(uvmap);
  unfurl_mesh_release(mesh);
  unfurl_volume_release(volume);
  unfurl_phantom_release(phantom);
  unfurl_context_release(ctx);
  return exit_code;
}
