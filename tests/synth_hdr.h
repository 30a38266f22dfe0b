/* HDR test clips' frames from radiances we know (issue 36), written from the standards and apart
 * from io/hdr.c, which decodes them: BT.709 radiance in reference whites (BT.2408: 203 cd/m2 for
 * PQ, a 75 % signal for HLG) to BT.2020 primaries (BT.2087), PQ's inverse EOTF or HLG's OETF
 * (BT.2100), and BT.2020's non-constant Y'CbCr, 10-bit narrow range, 4:2:0 with chroma co-sited
 * with the even columns and between the rows (MPEG's siting). ffmpeg wraps the planes:
 * -f rawvideo -pix_fmt yuv420p10le -s WxH -i FILE -c:v libx265 -x265-params lossless=1
 * -color_trc smpte2084|arib-std-b67 -color_primaries bt2020 -colorspace bt2020nc -color_range tv */
#ifndef JM_SYNTH_HDR_H
#define JM_SYNTH_HDR_H

#include <math.h>
#include <stdint.h>

static inline double jm_synth_pq_signal(double L)
{
    const double m1 = 2610.0 / 16384, m2 = 2523.0 / 4096 * 128, c1 = 3424.0 / 4096, c2 = 2413.0 / 4096 * 32, c3 = 2392.0 / 4096 * 32;
    const double y = pow((L > 0 ? L : 0) * 203 / 10000, m1);
    return pow((c1 + c2 * y) / (1 + c3 * y), m2);
}

static inline double jm_synth_hlg_signal(double L)
{
    const double a = 0.17883277, b = 1 - 4 * a, c = 0.5 - a * log(4 * a);
    double E = (L > 0 ? L : 0) * (exp((0.75 - c) / a) + b) / 12; /* scene light, 1 at a full signal */
    E = E < 1 ? E : 1;
    return E <= 1.0 / 12 ? sqrt(3 * E) : a * log(12 * E - b) + c;
}

/* rgb: W x H pixels of R, G, B radiance (W, H even); out: the Y plane (W x H) then Cb and Cr
 * (W/2 x H/2 each), the 10-bit codes of yuv420p10le. */
static inline void jm_synth_hdr_yuv(const double *rgb, int W, int H, int pq, uint16_t *out)
{
    static const double M[3][3] = {{0.627404, 0.329283, 0.043313}, {0.069097, 0.919540, 0.011362}, {0.016391, 0.088013, 0.895595}};
    uint16_t *Y = out, *Cb = out + (size_t)W * H, *Cr = Cb + (size_t)W / 2 * (H / 2);
    for (int y = 0; y < H; y += 2)
        for (int x = 0; x < W; x += 2) {
            double cb = 0, cr = 0;
            for (int k = 0; k < 4; k++) {
                const double *p = rgb + 3 * ((size_t)(y + k / 2) * W + x + k % 2);
                double e[3];
                for (int j = 0; j < 3; j++) {
                    const double l = M[j][0] * p[0] + M[j][1] * p[1] + M[j][2] * p[2];
                    e[j] = pq ? jm_synth_pq_signal(l) : jm_synth_hlg_signal(l);
                }
                const double yy = 0.2627 * e[0] + 0.6780 * e[1] + 0.0593 * e[2];
                Y[(size_t)(y + k / 2) * W + x + k % 2] = (uint16_t)lround(4 * (16 + 219 * yy));
                if (k % 2 == 0) cb += (e[2] - yy) / 1.8814 / 2, cr += (e[0] - yy) / 1.4746 / 2; /* the even column, both rows */
            }
            Cb[(size_t)(y / 2) * (W / 2) + x / 2] = (uint16_t)lround(4 * (128 + 224 * cb));
            Cr[(size_t)(y / 2) * (W / 2) + x / 2] = (uint16_t)lround(4 * (128 + 224 * cr));
        }
}

#endif
