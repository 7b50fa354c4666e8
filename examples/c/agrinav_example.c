/* Embedding the agrinav controller from C.
 *
 * Replays a step recording (the format of agrinav_controller::step::recording: magic "AGRINAVR",
 * u32 version 1, then one record per step, all little-endian) through the C ABI and prints one
 * canonical line per step: the same text Outputs::write_canonical_line produces on the Rust
 * side, with every double printed as the hex of its bits, so the two can be compared exactly.
 *
 *   cc -std=c11 -Wall -Wextra -Werror -I controller/include examples/c/agrinav_example.c \
 *      -L target/debug -lagrinav_controller -o agrinav_example
 *   LD_LIBRARY_PATH=target/debug ./agrinav_example steps.bin [config.toml] [repeat]
 *
 * `repeat` replays the recording that many times, shifting every time by the recording's span,
 * so long runs (e.g. 10 000 steps under valgrind) need only a short file. Only the last pass
 * is printed when repeat > 1.
 */
#include "agrinav.h"

#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
  const uint8_t *p;
  size_t len;
  size_t pos;
  int ok;
} reader;

static const uint8_t *take(reader *r, size_t n) {
  if (!r->ok || r->len - r->pos < n) {
    r->ok = 0;
    return NULL;
  }
  const uint8_t *q = r->p + r->pos;
  r->pos += n;
  return q;
}

static uint64_t rd_u64(reader *r) {
  const uint8_t *q = take(r, 8);
  uint64_t v = 0;
  for (int i = 7; q && i >= 0; i--) v = (v << 8) | q[i];
  return v;
}

static uint32_t rd_u32(reader *r) {
  const uint8_t *q = take(r, 4);
  uint32_t v = 0;
  for (int i = 3; q && i >= 0; i--) v = (v << 8) | q[i];
  return v;
}

static double rd_f64(reader *r) {
  uint64_t b = rd_u64(r);
  double d;
  memcpy(&d, &b, sizeof d);
  return d;
}

static float rd_f32(reader *r) {
  uint32_t b = rd_u32(r);
  float f;
  memcpy(&f, &b, sizeof f);
  return f;
}

static float *rd_f32s(reader *r, size_t *n) {
  *n = rd_u32(r);
  if (!r->ok || (r->len - r->pos) / 4 < *n) {
    r->ok = 0;
    return NULL;
  }
  float *v = malloc(*n ? *n * sizeof(float) : 1);
  if (!v) {
    r->ok = 0;
    return NULL;
  }
  for (size_t i = 0; i < *n; i++) v[i] = rd_f32(r);
  return v;
}

typedef struct {
  int64_t time_us;
  int has_scan, has_frame, has_odometry;
  AgrinavScan scan;
  float *ranges, *intensities;
  AgrinavFrame frame;
  uint8_t *pixels;
  AgrinavOdometry odometry;
} step_rec;

static void free_steps(step_rec *s, size_t n) {
  for (size_t i = 0; i < n; i++) {
    free(s[i].ranges);
    free(s[i].intensities);
    free(s[i].pixels);
  }
  free(s);
}

static step_rec *parse(const uint8_t *data, size_t len, size_t *count) {
  reader r = {data, len, 0, 1};
  const uint8_t *magic = take(&r, 8);
  if (!magic || memcmp(magic, "AGRINAVR", 8) != 0 || rd_u32(&r) != 1) return NULL;
  size_t cap = 64, n = 0;
  step_rec *steps = calloc(cap, sizeof *steps);
  if (!steps) return NULL;
  while (r.ok && r.pos < r.len) {
    if (n == cap) {
      step_rec *grown = realloc(steps, 2 * cap * sizeof *steps);
      if (!grown) break;
      steps = grown;
      memset(steps + cap, 0, cap * sizeof *steps);
      cap *= 2;
    }
    step_rec *s = &steps[n++];
    s->time_us = (int64_t)rd_u64(&r);
    const uint8_t *present = take(&r, 1);
    if (!present) break;
    if (*present & 1) {
      size_t nr, ni;
      s->has_scan = 1;
      s->scan.stamp_us = (int64_t)rd_u64(&r);
      s->scan.angle_min_rad = rd_f64(&r);
      s->scan.angle_increment_rad = rd_f64(&r);
      s->scan.range_min_m = rd_f32(&r);
      s->scan.range_max_m = rd_f32(&r);
      s->ranges = rd_f32s(&r, &nr);
      s->intensities = rd_f32s(&r, &ni);
      s->scan.ranges_m = s->ranges;
      s->scan.ranges_len = nr;
      s->scan.intensities = ni ? s->intensities : NULL;
      s->scan.intensities_len = ni;
      const uint8_t *has_pose = take(&r, 1);
      s->scan.has_sensor_pose = has_pose ? *has_pose != 0 : 0;
      s->scan.sensor_pose.x_m = rd_f64(&r);
      s->scan.sensor_pose.y_m = rd_f64(&r);
      s->scan.sensor_pose.yaw_rad = rd_f64(&r);
    }
    if (*present & 2) {
      s->has_frame = 1;
      s->frame.stamp_us = (int64_t)rd_u64(&r);
      s->frame.width = rd_u32(&r);
      s->frame.height = rd_u32(&r);
      s->frame.stride_bytes = rd_u32(&r);
      s->frame.pixel_format = rd_u32(&r);
      size_t dl = rd_u32(&r);
      const uint8_t *px = take(&r, dl);
      s->pixels = malloc(dl ? dl : 1);
      if (px && s->pixels) memcpy(s->pixels, px, dl);
      s->frame.data = s->pixels;
      s->frame.data_len = dl;
    }
    if (*present & 4) {
      s->has_odometry = 1;
      s->odometry.v_mps = rd_f64(&r);
      s->odometry.yaw_rate_radps = rd_f64(&r);
    }
  }
  if (!r.ok) {
    free_steps(steps, n);
    return NULL;
  }
  *count = n;
  return steps;
}

static uint8_t *slurp(const char *path, size_t *len) {
  FILE *f = fopen(path, "rb");
  if (!f) return NULL;
  size_t cap = 1 << 16, n = 0;
  uint8_t *buf = malloc(cap);
  while (buf) {
    size_t got = fread(buf + n, 1, cap - n, f);
    n += got;
    if (n < cap) break;
    uint8_t *grown = realloc(buf, cap * 2);
    if (!grown) {
      free(buf);
      buf = NULL;
      break;
    }
    buf = grown;
    cap *= 2;
  }
  fclose(f);
  *len = n;
  return buf;
}

static void hex(double v) {
  uint64_t b;
  memcpy(&b, &v, sizeof b);
  printf(" %016" PRIx64, b);
}

/* The canonical line of Outputs::write_canonical_line (controller/src/step.rs). */
static void print_line(const AgrinavOutputs *o, const AgrinavObstacle *obs, size_t nobs,
                       const AgrinavInterval *iv, size_t niv) {
  printf("t=%" PRId64 " mode=%u reason=%u faults=%x safety=%x", o->time_us, o->mode, o->reason,
         o->faults, o->safety);
  hex(o->v_mps);
  hex(o->omega_radps);
  hex(o->wheel_left_radps);
  hex(o->wheel_right_radps);
  hex(o->wheel_left_rpm);
  hex(o->wheel_right_rpm);
  if (o->has_lidar_direction)
    hex(o->lidar_direction_rad);
  else
    printf(" -");
  printf(" obs=%zu", nobs);
  for (size_t i = 0; i < nobs; i++) {
    hex(obs[i].x_m);
    hex(obs[i].y_m);
    hex(obs[i].danger_radius_m);
    hex(obs[i].diameter_m);
    printf(" %u", obs[i].point_count);
  }
  printf(" int=%zu", niv);
  for (size_t i = 0; i < niv; i++) {
    hex(iv[i].start_rad);
    hex(iv[i].end_rad);
  }
  const AgrinavVision *v = &o->vision;
  printf(" vis=%u %u %u %" PRIu64, v->valid, v->track_found, v->geometry_valid, v->track_pixels);
  hex(v->pc_left);
  hex(v->pc_right);
  hex(v->hue_threshold);
  hex(v->v_vis_mps);
  hex(v->theta_vis_deg);
  hex(v->lateral_offset_m);
  hex(v->track_angle_rad);
  printf("\n");
}

int main(int argc, char **argv) {
  if (argc < 2) {
    fprintf(stderr, "usage: %s RECORDING [CONFIG.toml] [REPEAT]\n", argv[0]);
    return 2;
  }
  size_t len = 0, cfg_len = 0, n = 0;
  uint8_t *data = slurp(argv[1], &len);
  if (!data) {
    fprintf(stderr, "cannot read %s\n", argv[1]);
    return 2;
  }
  step_rec *steps = parse(data, len, &n);
  free(data);
  if (!steps) {
    fprintf(stderr, "%s is not a valid step recording\n", argv[1]);
    return 2;
  }
  char *config = NULL;
  if (argc > 2 && argv[2][0] != '\0') {
    config = (char *)slurp(argv[2], &cfg_len);
    char *terminated = config ? realloc(config, cfg_len + 1) : NULL;
    if (!terminated) {
      fprintf(stderr, "cannot read %s\n", argv[2]);
      free(config);
      free_steps(steps, n);
      return 2;
    }
    config = terminated;
    config[cfg_len] = '\0';
  }
  long repeat = argc > 3 ? strtol(argv[3], NULL, 10) : 1;
  if (repeat < 1) repeat = 1;

  printf("# agrinav %s, ABI %u\n", agrinav_version(), agrinav_abi_version());
  char err[512];
  AgrinavController *ctrl = NULL;
  AgrinavStatus st = agrinav_create(config ? config : "", &ctrl, err, sizeof err);
  free(config);
  if (st != AGRINAV_STATUS_OK) {
    fprintf(stderr, "agrinav_create: %s: %s\n", agrinav_status_message(st), err);
    free_steps(steps, n);
    return 1;
  }

  size_t obs_cap = 16, iv_cap = 16;
  AgrinavObstacle *obs = malloc(obs_cap * sizeof *obs);
  AgrinavInterval *iv = malloc(iv_cap * sizeof *iv);
  int64_t span = n ? steps[n - 1].time_us - steps[0].time_us + 100000 : 0;
  int rc = 0;
  for (long pass = 0; pass < repeat && rc == 0; pass++) {
    int64_t shift = pass * span;
    for (size_t i = 0; i < n && rc == 0; i++) {
      step_rec *s = &steps[i];
      AgrinavScan scan = s->scan;
      AgrinavFrame frame = s->frame;
      scan.stamp_us += shift;
      frame.stamp_us += shift;
      AgrinavInputs in = {s->time_us + shift, s->has_scan ? &scan : NULL,
                          s->has_frame ? &frame : NULL, s->has_odometry ? &s->odometry : NULL};
      AgrinavOutputs out;
      st = agrinav_step(ctrl, &in, &out);
      if (st != AGRINAV_STATUS_OK) {
        fprintf(stderr, "agrinav_step at %" PRId64 ": %s\n", in.time_us,
                agrinav_status_message(st));
        rc = 1;
        break;
      }
      size_t nobs = 0, niv = 0;
      st = agrinav_obstacles(ctrl, obs, obs_cap, &nobs);
      if (st == AGRINAV_STATUS_BUFFER_TOO_SMALL) {
        /* grow to the count the library reported, then read again */
        free(obs);
        obs_cap = nobs;
        obs = malloc(obs_cap * sizeof *obs);
        st = agrinav_obstacles(ctrl, obs, obs_cap, &nobs);
      }
      if (st == AGRINAV_STATUS_OK) st = agrinav_intervals(ctrl, iv, iv_cap, &niv);
      if (st == AGRINAV_STATUS_BUFFER_TOO_SMALL) {
        free(iv);
        iv_cap = niv;
        iv = malloc(iv_cap * sizeof *iv);
        st = agrinav_intervals(ctrl, iv, iv_cap, &niv);
      }
      if (st != AGRINAV_STATUS_OK || nobs != out.obstacle_count || niv != out.interval_count) {
        fprintf(stderr, "reading lists: %s\n", agrinav_status_message(st));
        rc = 1;
        break;
      }
      if (pass == repeat - 1) print_line(&out, obs, nobs, iv, niv);
    }
  }
  free(obs);
  free(iv);
  free_steps(steps, n);
  st = agrinav_destroy(ctrl);
  if (st != AGRINAV_STATUS_OK) {
    fprintf(stderr, "agrinav_destroy: %s\n", agrinav_status_message(st));
    rc = 1;
  }
  return rc;
}
