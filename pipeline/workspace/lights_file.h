/* lights.json, the fitted lights of a workspace: its one reader and its one writer. */
#ifndef JM_LIGHTS_FILE_H
#define JM_LIGHTS_FILE_H

#include "../../specular/segment.h"
#include "../../specular/state.h"

#include <stdbool.h>
#include <stddef.h>

/* The most lights a workspace holds (tracks finds at most this many). */
#define JM_MAX_LIGHTS 16

/* A light's state in one frame. */
typedef enum { JM_LIGHT_OUT = 0, JM_LIGHT_ON = 1, JM_LIGHT_OFF = 2 } jm_light_state;

/* "out", "on", "off", indexed by jm_light_state. */
extern const char *const jm_light_state_names[3];

typedef struct {
    int n;                 /* lights, at most JM_MAX_LIGHTS */
    size_t nframes;        /* frames of the workspace the lights were fitted in */
    double *Q, *Q_linear;  /* n x 16: refined and linear dual quadrics (a segment's: its bead) */
    double *half;          /* n x 3: half the segment a "segment" light's bead is swept along (a
                              "panel": its first half axis); 0 for a "quadric" */
    double *half2;         /* n x 3: a "panel" light's second half axis; 0 for the other kinds */
    double *bulge;         /* n: a "segment" light's bulge (jm_segment); 0 for a "quadric" */
    unsigned char **state; /* n arrays of nframes jm_light_state */
    double **fit_iou;      /* n arrays of nframes: IoU of prediction and detection in the frames
                              used for fitting, NAN in the others */
    double **evidence;     /* n arrays of nframes: how well the frame shows the light's highlight
                              (jm_profile_evidence), NAN where not measured */
    double (*profile)[JM_STATE_RINGS]; /* n: the highlight's profile where detected (jm_profile_template) */
    double *evidence_threshold;        /* n: evidence above which a frame speaks for ON; NAN: none */
    double *rms_linear, *rms_refined; /* n: contour RMS in pixels */
    char (*refinement)[128];          /* n: the solver's one-line summary */
    char (*kind_choice)[512];         /* n: the kinds tried on its track and why this one won ("" when
                                         none was chosen, e.g. a "detected" light) */
    jm_ellipse **seen; /* n: NULL for a fitted light; a "detected" light's (highlights no fitted
                          light explains: a light that moves, one the tracks missed, a track no
                          kind fits) detection per frame, its fitted ellipse in undistorted pixels
                          (a = 0 where it has none): its shape there, predicted nowhere else */
} jm_lights;

/* Zeroed storage for n lights over nframes frames (states JM_LIGHT_OUT, fit_iou and evidence NAN). */
int jm_lights_alloc(jm_lights *L, int n, size_t nframes);
void jm_lights_free(jm_lights *L);

/* Light l as a jm_segment (h = 0 for a compact light), and its shape in frame i, whose view is Pm
 * (false: not predictable there, see jm_segment_shape; a "detected" light: its detection there,
 * false where it has none). */
void jm_lights_segment(const jm_lights *L, int l, jm_segment *s);
bool jm_lights_shape(const jm_lights *L, int l, size_t i, const double Pm[12], jm_shape *sh);

/* "quadric", "segment", "panel" or "detected" (jm_lights.seen). */
const char *jm_lights_kind(const jm_lights *L, int l);

/* Makes light l a "detected" one: seen[l] allocated, every frame without a detection. */
int jm_lights_make_detected(jm_lights *L, int l);

/* Whether light l is predicted in frame i (registered, with camera Pm): a registered frame where
 * it is on and its shape can be predicted (into *sh). */
bool jm_lights_predicted(const jm_lights *L, int l, size_t i, int registered, const double Pm[12], jm_shape *sh);

/* The frames light l was fitted on. */
int jm_lights_fit_count(const jm_lights *L, int l);

/* Loads ws/lights.json. nframes > 0: the workspace's frame count, which the file must match;
 * 0: any count (another workspace's lights, for jolimas predict). The caller frees L. */
int jm_lights_load(const char *ws, size_t nframes, jm_lights *L);

/* Whether ws has lights.json (the quadrics stage ran). */
int jm_lights_file_present(const char *ws);

/* out = ws/lights.json (for messages). */
int jm_lights_file_path(const char *ws, char *out, size_t n);

/* Writes ws/lights.json atomically: the frame names, the plane (n, d), and per light its ellipsoid
 * (centre, axes, rotation), its kind ("quadric", or "segment" with its half vector, ends and
 * length, its bulge, or "panel" with its two half axes, corners and size), dual quadrics, states with their evidence (and the profile and
 * threshold it was measured against), fit frames with their IoU, residuals and refinement summary;
 * a "detected" light has no ellipsoid or quadric but its detections, one per frame or null.
 * Fitted lights whose quadric is not an ellipsoid are JM_ERR_GEOMETRY. */
int jm_lights_save(const char *path, const jm_lights *L, char *const *frame_names, const double normal[3], double d);

#endif
