#include <sgp.h>
#include <stdio.h>

int main(void) {
  sgp_model *model;
  sgp_workspace *ws;
  if (sgp_model_preset("tsai2000", &model) != SGP_OK || sgp_workspace_new(model, &ws) != SGP_OK) return 1;
  sgp_sample_in s = {.t = 0.0, .a = {-1.5, 0.0, 1.0}}; /* x: at (-1.5, 0, 1) m, level, at rest */
  sgp_request inverse = {.kind = SGP_KIND_INVERSE};
  sgp_sample_out out = {0};
  sgp_result r = sgp_workspace_solve(ws, &inverse, &s, 1, &out, 1, NULL);
  printf("%s, %s: tau_1 = %.3f N\n", sgp_result_str(r), sgp_status_str(out.status), out.a[0]);
  sgp_workspace_free(ws);
  sgp_model_free(model);
  return r != SGP_OK || out.status != SGP_STATUS_OK;
}
