/* Test peer for agrinav's generated LCM codecs, built against lcm-gen's C output (Debian
 * liblcm-bin 1.3.1) and liblcm-dev by lcm-types/tests/peer_c.rs.
 *
 *   driver hash                 prints "<c type name> <fingerprint hex>" for every type
 *   driver sample  <type>       writes lcm-gen's encoding of the sample value of <type>
 *   driver reencode <type>      decodes stdin with lcm-gen's decoder (must consume every byte)
 *                               and writes lcm-gen's re-encoding to stdout
 *
 * The sample values mirror `samples.rs` field by field. */
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "agrinav_drive_command_t.h"
#include "agrinav_obstacle_list_t.h"
#include "agrinav_status_t.h"
#include "bot_core_image_t.h"
#include "bot_core_planar_lidar_t.h"
#include "lcmtest_arrays_t.h"
#include "lcmtest_inner_point_t.h"
#include "lcmtest_primitives_t.h"
#include "lcmtest_tree_t.h"

#define ALL_TYPES(X) \
    X(bot_core_planar_lidar_t) X(bot_core_image_t) X(bot_core_image_metadata_t) \
    X(agrinav_drive_command_t) X(agrinav_status_t) X(agrinav_obstacle_t) \
    X(agrinav_obstacle_list_t) X(lcmtest_primitives_t) X(lcmtest_arrays_t) \
    X(lcmtest_tree_t) X(lcmtest_inner_point_t)

static int emit(const void *buf, int n) {
    if (n < 0) { fprintf(stderr, "encode failed: %d\n", n); return 4; }
    fwrite(buf, 1, (size_t)n, stdout);
    return 0;
}

#define ENCODE_AND_EMIT(T, vp) do { \
    int sz_ = T##_encoded_size(vp); void *b_ = malloc((size_t)sz_); \
    int rc_ = emit(b_, T##_encode(b_, 0, sz_, vp)); free(b_); return rc_; } while (0)

static int sample_planar_lidar(void) {
    static float ranges[5], intens[5];
    for (int i = 0; i < 5; i++) { ranges[i] = 0.5f + 0.25f * (float)i; intens[i] = 10.0f * (float)i; }
    bot_core_planar_lidar_t v = {
        .utime = 1700000000123456LL, .nranges = 5, .ranges = ranges,
        .nintensities = 5, .intensities = intens, .rad0 = -2.25f, .radstep = 0.0078125f };
    ENCODE_AND_EMIT(bot_core_planar_lidar_t, &v);
}

static int sample_image(void) {
    static uint8_t data[24], v0[2] = {1, 2};
    for (int i = 0; i < 24; i++) data[i] = (uint8_t)((i * 7) & 0xff);
    static bot_core_image_metadata_t md[2];
    md[0].key = "exposure"; md[0].n = 2; md[0].value = v0;
    md[1].key = ""; md[1].n = 0; md[1].value = NULL;
    bot_core_image_t v = {
        .utime = 42, .width = 4, .height = 2, .row_stride = 12,
        .pixelformat = BOT_CORE_IMAGE_T_PIXEL_FORMAT_RGB, .size = 24, .data = data,
        .nmetadata = 2, .metadata = md };
    ENCODE_AND_EMIT(bot_core_image_t, &v);
}

static int sample_drive_command(void) {
    agrinav_drive_command_t v = {
        .utime = 123, .v_mps = 0.25, .omega_radps = -0.5, .left_wheel_radps = 1.5,
        .right_wheel_radps = 2.5, .left_wheel_rpm = 14.25, .right_wheel_rpm = 23.875,
        .mode = AGRINAV_DRIVE_COMMAND_T_MODE_AVOID };
    ENCODE_AND_EMIT(agrinav_drive_command_t, &v);
}

static int sample_status(void) {
    agrinav_status_t v = {
        .utime = 9, .mode = 2, .reason = AGRINAV_STATUS_T_REASON_SCAN_STALE,
        .mode_reason = "scan stale: 0.5 s old",
        .input_faults = AGRINAV_STATUS_T_FAULT_SCAN_STALE | AGRINAV_STATUS_T_FAULT_CAMERA_MISSING,
        .safety_flags = AGRINAV_STATUS_T_SAFETY_STOP_SCAN_STALE,
        .track_found = 1, .lateral_offset_m = -0.125, .track_angle_rad = 0.0625,
        .steps = 1, .scans_received = 2, .images_received = 3, .malformed_scans = 4,
        .malformed_images = 5, .stale_stops = 6 };
    ENCODE_AND_EMIT(agrinav_status_t, &v);
}

static int sample_obstacle_list(void) {
    static agrinav_obstacle_t obs[2] = {
        {.x_m = 1.0, .y_m = -0.5, .danger_radius_m = 0.375, .diameter_m = 0.25, .point_count = 12},
        {.x_m = 2.5, .y_m = 0.75, .danger_radius_m = 0.5, .diameter_m = 0.5, .point_count = 30} };
    agrinav_obstacle_list_t v = { .utime = 77, .scan_utime = 70, .nobstacles = 2, .obstacles = obs };
    ENCODE_AND_EMIT(agrinav_obstacle_list_t, &v);
}

static lcmtest_primitives_t prim_sample(void) {
    lcmtest_primitives_t p = {
        .i8 = -5, .i16 = -300, .i32 = -70000, .i64 = -5000000000LL, .b = 250, .f = 3.5f,
        .d = -1e-300, .s = "h\xc3\xa9llo", .flag = 1 };
    return p;
}

static int sample_primitives(void) {
    lcmtest_primitives_t v = prim_sample();
    ENCODE_AND_EMIT(lcmtest_primitives_t, &v);
}

static int sample_arrays(void) {
    lcmtest_arrays_t v;
    memset(&v, 0, sizeof v);
    v.n = 2; v.m = 3; v.k = 1;
    for (int i = 0; i < 2; i++)
        for (int j = 0; j < 3; j++) v.fixed2[i][j] = (double)(i * 3 + j + 1) / 8.0;
    static float var[2] = {0.5f, -0.5f};
    v.var = var;
    static int64_t mixed_rows[2][2] = {{1, -1}, {2, -2}};
    static int64_t *mixed[2] = {mixed_rows[0], mixed_rows[1]};
    v.mixed = mixed;
    static uint8_t m2_rows[2][3] = {{1, 2, 3}, {4, 5, 6}};
    static uint8_t *mixed2[2] = {m2_rows[0], m2_rows[1]};
    v.mixed2 = mixed2;
    static int32_t vv_rows[2][3] = {{-1, -2, -3}, {-4, -5, -6}};
    static int32_t *vv[2] = {vv_rows[0], vv_rows[1]};
    v.vv = vv;
    static char *names[3] = {"a", "", "xyz"};
    v.names = names;
    static int8_t bits[1] = {1};
    v.bits = bits;
    memset(&v.prims[0], 0, sizeof v.prims[0]);
    v.prims[0].s = "";
    v.prims[1] = prim_sample();
    static uint8_t mv[1] = {9};
    static bot_core_image_metadata_t meta[1];
    meta[0].key = "k"; meta[0].n = 1; meta[0].value = mv;
    v.meta = meta;
    static lcmtest_inner_point_t pt_rows[2][2];
    static lcmtest_inner_point_t *pts[2] = {pt_rows[0], pt_rows[1]};
    for (int i = 0; i < 2; i++)
        for (int j = 0; j < 2; j++) {
            pt_rows[i][j].xy[0] = i; pt_rows[i][j].xy[1] = j; pt_rows[i][j].type = i * 2 + j;
        }
    v.pts = pts;
    v.a = 1; v.b[0] = 2; v.b[1] = 3; v.b[2] = 4; v.c = 5;
    ENCODE_AND_EMIT(lcmtest_arrays_t, &v);
}

static int sample_tree(void) {
    static lcmtest_tree_t a1 = {.label = "a1", .nchildren = 0, .children = NULL};
    static lcmtest_tree_t kids[2];
    kids[0].label = "a"; kids[0].nchildren = 1; kids[0].children = &a1;
    kids[1].label = "b"; kids[1].nchildren = 0; kids[1].children = NULL;
    lcmtest_tree_t v = {.label = "root", .nchildren = 2, .children = kids};
    ENCODE_AND_EMIT(lcmtest_tree_t, &v);
}

static int sample_point(void) {
    lcmtest_inner_point_t v = {.xy = {-1.5, 2.0}, .type = 7};
    ENCODE_AND_EMIT(lcmtest_inner_point_t, &v);
}

static uint8_t *read_stdin(int *len) {
    size_t cap = 1 << 16, n = 0;
    uint8_t *buf = malloc(cap);
    size_t got;
    while ((got = fread(buf + n, 1, cap - n, stdin)) > 0) {
        n += got;
        if (n == cap) { cap *= 2; buf = realloc(buf, cap); }
    }
    *len = (int)n;
    return buf;
}

#define REENCODE(T) if (!strcmp(name, #T)) { \
    T v; memset(&v, 0, sizeof v); \
    int got = T##_decode(in, 0, len, &v); \
    if (got != len) { fprintf(stderr, "lcm-gen decode of %s returned %d for %d bytes\n", #T, got, len); return 3; } \
    int sz = T##_encoded_size(&v); void *out = malloc((size_t)sz); \
    int rc = emit(out, T##_encode(out, 0, sz, &v)); free(out); T##_decode_cleanup(&v); return rc; }

#define PRINT_HASH(T) printf("%s %016" PRIx64 "\n", #T, (uint64_t)__##T##_get_hash());

int main(int argc, char **argv) {
    if (argc >= 2 && !strcmp(argv[1], "hash")) { ALL_TYPES(PRINT_HASH) return 0; }
    if (argc < 3) { fprintf(stderr, "usage: driver hash | sample T | reencode T\n"); return 2; }
    const char *name = argv[2];
    if (!strcmp(argv[1], "sample")) {
        if (!strcmp(name, "bot_core_planar_lidar_t")) return sample_planar_lidar();
        if (!strcmp(name, "bot_core_image_t")) return sample_image();
        if (!strcmp(name, "agrinav_drive_command_t")) return sample_drive_command();
        if (!strcmp(name, "agrinav_status_t")) return sample_status();
        if (!strcmp(name, "agrinav_obstacle_list_t")) return sample_obstacle_list();
        if (!strcmp(name, "lcmtest_primitives_t")) return sample_primitives();
        if (!strcmp(name, "lcmtest_arrays_t")) return sample_arrays();
        if (!strcmp(name, "lcmtest_tree_t")) return sample_tree();
        if (!strcmp(name, "lcmtest_inner_point_t")) return sample_point();
        fprintf(stderr, "no sample for %s\n", name);
        return 2;
    }
    if (!strcmp(argv[1], "reencode")) {
        int len;
        uint8_t *in = read_stdin(&len);
        ALL_TYPES(REENCODE)
        fprintf(stderr, "unknown type %s\n", name);
        return 2;
    }
    return 2;
}
