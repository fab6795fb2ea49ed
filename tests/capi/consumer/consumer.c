/* Consumer of an installed libunfurl: flattens a 4 x 3 grid with LSCM and prints its L2 stretch. */
#include <stdio.h>

#include "unfurl/unfurl.h"

int main(void) {
  double positions[5 * 4 * 3];
  uint32_t faces[4 * 3 * 2 * 3];
  unfurl_context_t* ctx = NULL;
  unfurl_mesh_t* mesh = NULL;
  unfurl_uvmap_t* uv = NULL;
  unfurl_flatten_options_t options;
  unfurl_metrics_t metrics;
  int i, j, f = 0, ok = 0;
  for (j = 0; j < 4; ++j) {
    for (i = 0; i < 5; ++i) {
      positions[3 * (j * 5 + i)] = i;
      positions[3 * (j * 5 + i) + 1] = j;
      positions[3 * (j * 5 + i) + 2] = 0.0;
    }
  }
  for (j = 0; j < 3; ++j) {
    for (i = 0; i < 4; ++i) {
      const uint32_t a = (uint32_t)(j * 5 + i), b = a + 1, c = a + 6, d = a + 5;
      faces[f++] = a, faces[f++] = b, faces[f++] = c;
      faces[f++] = a, faces[f++] = c, faces[f++] = d;
    }
  }
  unfurl_flatten_options_init(&options, sizeof options);
  options.method = UNFURL_FLATTEN_LSCM;
  metrics.struct_size = sizeof metrics;
  if (unfurl_context_create(NULL, &ctx) == UNFURL_STATUS_OK &&
      unfurl_mesh_create(ctx, 20, positions, 24, faces, NULL, &mesh) == UNFURL_STATUS_OK &&
      unfurl_flatten(mesh, &options, &uv) == UNFURL_STATUS_OK &&
      unfurl_uvmap_compute_metrics(uv, &metrics) == UNFURL_STATUS_OK) {
    printf("unfurl %s: L2 %.6f\n", unfurl_version(NULL, NULL, NULL), metrics.l2);
    ok = metrics.l2 > 0.999999 && metrics.l2 < 1.000001;
  } else {
    fprintf(stderr, "failed: %s\n", unfurl_last_error(ctx));
  }
  unfurl_uvmap_release(uv);
  unfurl_mesh_release(mesh);
  unfurl_context_release(ctx);
  return ok ? 0 : 1;
}
