/* Synthetic captures with ground truth, in the layout of ../shared/dev-data: a procedurally
 * textured table top (with flat white patches as clutter), Blinn-Phong point and tube lights or
 * true ellipsoids (the model's own lights), a handheld camera walking an arc, lights switching
 * off, motion blur, noise and clipping. Deterministic from a seed, whatever the thread count. */
#ifndef JM_SYNTH_SCENE_H
#define JM_SYNTH_SCENE_H

#define JM_SYNTH_MAX_LIGHTS 4

typedef struct {
    int width, height, frames;
    double focal;
    double arc_deg, radius, height_m; /* camera path */
    double shake;                     /* hand shake (m) */
    int nlights;
    double light[JM_SYNTH_MAX_LIGHTS][3];
    double intensity[JM_SYNTH_MAX_LIGHTS];
    double length[JM_SYNTH_MAX_LIGHTS]; /* 0: a point light; > 0: a tube this long (m), horizontal, its intensity spread over it, */
    double yaw[JM_SYNTH_MAX_LIGHTS];    /* along (cos yaw, sin yaw, 0), centred on light[] */
    double breadth[JM_SYNTH_MAX_LIGHTS]; /* > 0 with a length: a panel, length x breadth (m), horizontal at light[]:
                                           specular (radiance 1.5 ks) where the mirrored ray passes within 2 cm of it,
                                           a glow falling off beyond (an LED ceiling panel) */
    double ellipsoid[JM_SYNTH_MAX_LIGHTS][3]; /* > 0: the model's own light, an ellipsoid with these
                                          semi-axes (x, y, z, turned by yaw about z) at light[]:
                                          specular (radiance 1.5 ks) exactly where the mirrored ray
                                          meets it, so the true masks are its predicted conics */
    double sway[JM_SYNTH_MAX_LIGHTS][3]; /* a point light or tube that moves (a swinging pendant, a
                                            lamp carried along): from light[] - sway / 2 at the
                                            first frame to light[] + sway / 2 at the last, evenly */
    int off_from[JM_SYNTH_MAX_LIGHTS], off_to[JM_SYNTH_MAX_LIGHTS]; /* 1-based frames, 0 = never off */
    double shininess, ks;
    double noise;      /* std-dev of pixel noise (0-255 levels) */
    double blur_px;    /* horizontal motion blur (box, pixels) of frames blur_from..blur_to (1-based) */
    int blur_from, blur_to;
    int white_patches; /* clutter: flat white squares on the table */
    int bricks;        /* the table is a periodic brick-pattern tile (14 x 7 cm bricks, light grout, a
                          faint per-brick tint) instead of granite: SfM's matches slip by a period */
    double contrast;   /* the table's texture contrast: 1 the granite as it is; below 1 a dark top (its mean
                          albedo 0.06) with that share of the granite's variation (dark lacquer: SfM
                          finds few features); bricks ignore it */
    int boxes;         /* clutter off the plane: this many textured boxes standing on the table */
    int white_boxes;   /* those boxes painted white */
    int occluder;      /* > 0: a 7 x 7 x 14 cm box stands just in front of light 0's highlight as seen
                          from this 1-based frame, shifted sideways by occluder_side (m) so that it
                          hides part of the highlight for several frames */
    double occluder_side;
    int white_sheet;   /* > 0: a flat white square sheet (half size white_sheet_half, m) lies where
                          light white_sheet - 1's highlight would be in the middle of its off range */
    double white_sheet_half;
    double exposure_drift; /* auto-exposure drift: frame f's image is (1 + d (2 f / (frames - 1) - 1)) times
                              the scene's radiance (from 1 - d to 1 + d along the walk); the masks stay the scene's */
    int hdr;           /* 1 PQ, 2 HLG: also writes hdr.yuv, every frame's radiance unclipped (1 = the 8-bit
                          frames' white = the reference white) with the same noise (its codes' noise carried
                          through the sRGB curve), as 10-bit BT.2020 Y'CbCr 4:2:0 (tests/synth_hdr.h); --blur's
                          motion blur is not applied to it */
    unsigned long long seed;
} jm_synth_opts;

/* One light at (-0.15, 0.25, 1.4), 30 frames at 640x480, f 500, 100 deg arc at 1 m. */
void jm_synth_opts_init(jm_synth_opts *o);

/* Renders into dir: images/frame_0001.png..., gt/scene.json, gt/cameras.txt, gt/images.txt,
 * gt/points3D.txt (points on the table), gt/mask_L<i>_<f>.png (specular radiance >= 0.5), and with
 * o->hdr hdr.yuv (its frames in order). */
int jm_synth_render(const jm_synth_opts *o, const char *dir);

/* Frame f's (0-based) exposure: its image's radiance over the scene's. */
double jm_synth_exposure(const jm_synth_opts *o, int f);

/* Pose of frame i (0-based): world->camera R, t. */
void jm_synth_pose(const jm_synth_opts *o, int i, double R[9], double t[3]);

#endif
