#include "exr.h"

#include "../core/status.h"

#include <Imath/half.h>
#include <openexr.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static _Thread_local char exr_msg[512];

static void on_error(exr_const_context_t ctx, exr_result_t code, const char *msg)
{
    (void)ctx;
    snprintf(exr_msg, sizeof exr_msg, "%s (%s)", msg, exr_get_default_error_message(code));
}

#define CHECK(call, what)                                                                        \
    do {                                                                                         \
        exr_result_t r_ = (call);                                                                \
        if (r_ != EXR_ERR_SUCCESS) {                                                             \
            rc = jm_fail(kind, "%s: %s: %s", path, what, exr_msg[0] ? exr_msg : exr_get_default_error_message(r_)); \
            goto done;                                                                           \
        }                                                                                        \
    } while (0)

int jm_exr_write(const char *path, int W, int H, const jm_exr_plane *planes, int nplanes, const jm_exr_attr *attrs, int nattrs, int compression)
{
    return jm_exr_write_window(path, W, H, NULL, planes, nplanes, attrs, nattrs, compression);
}

int jm_exr_write_window(const char *path, int W, int H, const int window[4], const jm_exr_plane *planes, int nplanes, const jm_exr_attr *attrs,
                        int nattrs, int compression)
{
    static const exr_compression_t comp[] = {EXR_COMPRESSION_PIZ, EXR_COMPRESSION_ZIP, EXR_COMPRESSION_ZIPS, EXR_COMPRESSION_RLE,
                                             EXR_COMPRESSION_NONE};
    exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
    init.error_handler_fn = on_error;
    exr_context_t ctx = NULL;
    exr_encode_pipeline_t enc;
    int have_enc = 0, rc = JM_OK, part, kind = JM_ERR_IO;
    exr_msg[0] = '\0';
    CHECK(exr_start_write(&ctx, path, EXR_INTERMEDIATE_TEMP_FILE, &init), "cannot create");
    CHECK(exr_add_part(ctx, NULL, EXR_STORAGE_SCANLINE, &part), "add part");
    CHECK(exr_initialize_required_attr_simple(ctx, part, W, H, comp[compression >= 0 && compression <= JM_EXR_NONE ? compression : 0]), "header");
    exr_attr_box2i_t dw;
    dw.min.x = window ? window[0] : 0, dw.min.y = window ? window[1] : 0;
    dw.max.x = window ? window[2] : W - 1, dw.max.y = window ? window[3] : H - 1;
    if (dw.min.x < 0 || dw.min.y < 0 || dw.max.x >= W || dw.max.y >= H || dw.min.x > dw.max.x || dw.min.y > dw.max.y) {
        rc = jm_fail(JM_ERR_INTERNAL, "%s: data window (%d, %d)-(%d, %d) not in the %dx%d image", path, dw.min.x, dw.min.y, dw.max.x, dw.max.y, W, H);
        goto done;
    }
    CHECK(exr_set_data_window(ctx, part, &dw), "data window");
    for (int i = 0; i < nplanes; i++) {
        int rgb = !strcmp(planes[i].name, "R") || !strcmp(planes[i].name, "G") || !strcmp(planes[i].name, "B");
        CHECK(exr_add_channel(ctx, part, planes[i].name, EXR_PIXEL_HALF,
                              rgb ? EXR_PERCEPTUALLY_LOGARITHMIC : EXR_PERCEPTUALLY_LINEAR, 1, 1),
              "add channel");
    }
    for (int i = 0; i < nattrs; i++) {
        const jm_exr_attr *a = &attrs[i];
        switch (a->type) {
        case JM_EXR_STRING: CHECK(exr_attr_set_string(ctx, part, a->name, a->s), a->name); break;
        case JM_EXR_INT: CHECK(exr_attr_set_int(ctx, part, a->name, a->i), a->name); break;
        case JM_EXR_DOUBLE: CHECK(exr_attr_set_double(ctx, part, a->name, a->m[0]), a->name); break;
        case JM_EXR_V3D: {
            exr_attr_v3d_t v = {.x = a->m[0], .y = a->m[1], .z = a->m[2]};
            CHECK(exr_attr_set_v3d(ctx, part, a->name, &v), a->name);
            break;
        }
        case JM_EXR_M33D: {
            exr_attr_m33d_t m;
            for (int k = 0; k < 9; k++) m.m[k] = a->m[k];
            CHECK(exr_attr_set_m33d(ctx, part, a->name, &m), a->name);
            break;
        }
        case JM_EXR_M44D: {
            exr_attr_m44d_t m;
            for (int k = 0; k < 16; k++) m.m[k] = a->m[k];
            CHECK(exr_attr_set_m44d(ctx, part, a->name, &m), a->name);
            break;
        }
        case JM_EXR_M44F: {
            exr_attr_m44f_t m;
            for (int k = 0; k < 16; k++) m.m[k] = (float)a->m[k];
            CHECK(exr_attr_set_m44f(ctx, part, a->name, &m), a->name);
            break;
        }
        }
    }
    CHECK(exr_write_header(ctx), "write header");
    int32_t spc;
    CHECK(exr_get_scanlines_per_chunk(ctx, part, &spc), "chunk size");
    for (int y = dw.min.y; y <= dw.max.y; y += spc) {
        exr_chunk_info_t ci;
        CHECK(exr_write_scanline_chunk_info(ctx, part, y, &ci), "chunk info");
        if (!have_enc) {
            CHECK(exr_encoding_initialize(ctx, part, &ci, &enc), "encoder");
            have_enc = 1;
        } else {
            CHECK(exr_encoding_update(ctx, part, &ci, &enc), "encoder");
        }
        for (int c = 0; c < enc.channel_count; c++) {
            exr_coding_channel_info_t *ch = &enc.channels[c];
            const jm_exr_plane *src = NULL;
            for (int i = 0; i < nplanes && !src; i++)
                if (!strcmp(planes[i].name, ch->channel_name)) src = &planes[i];
            const int half = src->half != NULL, bytes = half ? 2 : 4;
            ch->user_data_type = half ? EXR_PIXEL_HALF : EXR_PIXEL_FLOAT;
            ch->user_bytes_per_element = (int16_t)bytes;
            ch->user_pixel_stride = bytes;
            ch->user_line_stride = bytes * W;
            const size_t at = (size_t)y * W + (size_t)dw.min.x;
            ch->encode_from_ptr = half ? (const uint8_t *)(src->half + at) : (const uint8_t *)(src->data + at);
        }
        if (y == dw.min.y) CHECK(exr_encoding_choose_default_routines(ctx, part, &enc), "encoder routines");
        CHECK(exr_encoding_run(ctx, part, &enc), "encode");
    }
done:
    if (have_enc) exr_encoding_destroy(ctx, &enc);
    if (ctx) {
        exr_result_t fr = exr_finish(&ctx); /* renames the temp file only if everything was written */
        if (rc == JM_OK && fr != EXR_ERR_SUCCESS) rc = jm_fail(JM_ERR_IO, "%s: cannot finish: %s", path, exr_get_default_error_message(fr));
    }
    return rc;
}

uint16_t jm_exr_half(float f) { return imath_float_to_half(f); }

void jm_exr_free(jm_exr_image *img)
{
    if (!img) return;
    for (int i = 0; i < img->nchannels; i++) free(img->data[i]);
    memset(img, 0, sizeof *img);
}

const float *jm_exr_channel(const jm_exr_image *img, const char *name)
{
    for (int i = 0; i < img->nchannels; i++)
        if (!strcmp(img->names[i], name)) return img->data[i];
    return NULL;
}

int jm_exr_read(const char *path, int max_dim, jm_exr_image *img)
{
    memset(img, 0, sizeof *img);
    exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
    init.error_handler_fn = on_error;
    if (max_dim > 0) init.max_image_width = init.max_image_height = max_dim;
    exr_context_t ctx = NULL;
    exr_decode_pipeline_t dec;
    int have_dec = 0, rc = JM_OK, kind = JM_ERR_INPUT, nparts;
    exr_msg[0] = '\0';
    CHECK(exr_start_read(&ctx, path, &init), "cannot read");
    CHECK(exr_get_count(ctx, &nparts), "parts");
    if (nparts != 1) { rc = jm_fail(JM_ERR_INPUT, "%s: %d parts, expected 1", path, nparts); goto done; }
    exr_storage_t st;
    CHECK(exr_get_storage(ctx, 0, &st), "storage");
    if (st != EXR_STORAGE_SCANLINE) { rc = jm_fail(JM_ERR_INPUT, "%s: not a scanline image (tiled or deep)", path); goto done; }
    exr_attr_box2i_t dw, disp;
    CHECK(exr_get_data_window(ctx, 0, &dw), "data window");
    CHECK(exr_get_display_window(ctx, 0, &disp), "display window");
    int W = disp.max.x - disp.min.x + 1, H = disp.max.y - disp.min.y + 1;
    if (W <= 0 || H <= 0 || (max_dim > 0 && (W > max_dim || H > max_dim))) {
        rc = jm_fail(JM_ERR_INPUT, "%s: image size %dx%d out of range", path, W, H);
        goto done;
    }
    if (dw.min.x < disp.min.x || dw.min.y < disp.min.y || dw.max.x > disp.max.x || dw.max.y > disp.max.y) {
        rc = jm_fail(JM_ERR_INPUT, "%s: data window (%d, %d)-(%d, %d) outside the display window (%d, %d)-(%d, %d)", path, dw.min.x, dw.min.y,
                     dw.max.x, dw.max.y, disp.min.x, disp.min.y, disp.max.x, disp.max.y);
        goto done;
    }
    const exr_attr_chlist_t *chl;
    CHECK(exr_get_channels(ctx, 0, &chl), "channels");
    if (chl->num_channels > JM_EXR_MAX_CHANNELS) { rc = jm_fail(JM_ERR_INPUT, "%s: %d channels, at most %d", path, chl->num_channels, JM_EXR_MAX_CHANNELS); goto done; }
    img->width = W, img->height = H;
    for (int c = 0; c < chl->num_channels; c++) {
        if (chl->entries[c].x_sampling != 1 || chl->entries[c].y_sampling != 1) {
            rc = jm_fail(JM_ERR_INPUT, "%s: channel %s is subsampled", path, chl->entries[c].name.str);
            goto done;
        }
        snprintf(img->names[c], sizeof img->names[c], "%s", chl->entries[c].name.str);
        img->data[c] = calloc((size_t)W * (size_t)H, sizeof(float)); /* 0 outside the data window */
        img->nchannels = c + 1;
        if (!img->data[c]) { rc = jm_nomem(path); goto done; }
    }
    int32_t spc;
    CHECK(exr_get_scanlines_per_chunk(ctx, 0, &spc), "chunk size");
    for (int y = dw.min.y; y <= dw.max.y; y += spc) {
        exr_chunk_info_t ci;
        CHECK(exr_read_scanline_chunk_info(ctx, 0, y, &ci), "chunk info");
        if (!have_dec) {
            CHECK(exr_decoding_initialize(ctx, 0, &ci, &dec), "decoder");
            have_dec = 1;
        } else {
            CHECK(exr_decoding_update(ctx, 0, &ci, &dec), "decoder");
        }
        for (int c = 0; c < dec.channel_count; c++) {
            exr_coding_channel_info_t *ch = &dec.channels[c];
            float *dst = (float *)jm_exr_channel(img, ch->channel_name);
            ch->user_data_type = EXR_PIXEL_FLOAT;
            ch->user_bytes_per_element = 4;
            ch->user_pixel_stride = 4;
            ch->user_line_stride = 4 * W;
            ch->decode_to_ptr = dst ? (uint8_t *)(dst + (size_t)(ci.start_y - disp.min.y) * W + (dw.min.x - disp.min.x)) : NULL;
        }
        if (y == dw.min.y) CHECK(exr_decoding_choose_default_routines(ctx, 0, &dec), "decoder routines");
        CHECK(exr_decoding_run(ctx, 0, &dec), "decode");
    }
done:
    if (have_dec) exr_decoding_destroy(ctx, &dec);
    if (ctx) exr_finish(&ctx);
    if (rc) jm_exr_free(img);
    return rc;
}

int jm_exr_read_attr_string(const char *path, const char *name, char **out)
{
    *out = NULL;
    exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
    init.error_handler_fn = on_error;
    exr_context_t ctx = NULL;
    int rc = JM_OK, kind = JM_ERR_INPUT;
    int32_t len;
    const char *s;
    CHECK(exr_start_read(&ctx, path, &init), "cannot read");
    CHECK(exr_attr_get_string(ctx, 0, name, &len, &s), name);
    if (!(*out = malloc((size_t)len + 1))) rc = jm_nomem(path);
    else memcpy(*out, s, (size_t)len), (*out)[len] = '\0';
done:
    if (ctx) exr_finish(&ctx);
    return rc;
}

int jm_exr_read_attr_num(const char *path, const char *name, int type, double *v)
{
    exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
    init.error_handler_fn = on_error;
    exr_context_t ctx = NULL;
    int rc = JM_OK, kind = JM_ERR_INPUT;
    CHECK(exr_start_read(&ctx, path, &init), "cannot read");
    if (type == JM_EXR_M44D) {
        exr_attr_m44d_t a;
        CHECK(exr_attr_get_m44d(ctx, 0, name, &a), name);
        for (int k = 0; k < 16; k++) v[k] = a.m[k];
    } else if (type == JM_EXR_DOUBLE) {
        CHECK(exr_attr_get_double(ctx, 0, name, v), name);
    } else if (type == JM_EXR_V3D) {
        exr_attr_v3d_t a;
        CHECK(exr_attr_get_v3d(ctx, 0, name, &a), name);
        v[0] = a.x, v[1] = a.y, v[2] = a.z;
    } else {
        int32_t i;
        CHECK(exr_attr_get_int(ctx, 0, name, &i), name);
        *v = i;
    }
done:
    if (ctx) exr_finish(&ctx);
    return rc;
}
