/* Extended lights (issue 17): a bead quadric swept along a 3D segment. Its mirrored projection is
 * the union of the bead's conics along the segment: a capsule whose width follows the bead (the
 * light's size with the surface's roughness). A compact light is the same with a zero segment,
 * so every consumer handles both kinds through one jm_shape. Pure C. */
#ifndef JM_SEGMENT_H
#define JM_SEGMENT_H

#include "conic.h"
#include "lsq.h"

#include <stdbool.h>

typedef struct {
    double Q[16]; /* the bead: dual quadric (an ellipsoid, Q*44 = -1) at the segment's middle */
    double h[3];  /* half the segment: the bead runs from centre - h to centre + h (0: compact) */
    double bulge; /* the bead at t in [-1, 1] along it is Q scaled by sqrt(1 + bulge (1 - t^2)):
                   * Q's size at the ends, wider in the middle (> 0; a rough surface's highlight
                   * of a tube, brighter in the middle); 0 for a compact light */
} jm_segment;

#define JM_CHAIN_MAX 160

/* A light's predicted highlight in one view: the bead's conics along the segment (one for a
 * compact light), and the ellipse with the same centre and second moments as their union. */
typedef struct {
    int n;
    jm_ellipse e[JM_CHAIN_MAX];
    jm_ellipse equiv;
} jm_shape;

bool jm_segment_is_compact(const jm_segment *s);
/* The bead's centre and the segment's end points (centre -/+ h). */
void jm_segment_ends(const jm_segment *s, double c[3], double a[3], double b[3]);

/* The shape seen by mirrored camera Pm (undistorted pixels): consecutive conics at most
 * `spacing` x the smaller end's minor semi-axis apart (0.5 when spacing <= 0). False when the
 * bead at either end is no ellipse in front of the camera (see jm_predict_has_conic). */
bool jm_segment_shape(const double Pm[12], const jm_segment *s, double spacing, jm_shape *out);

/* Signed distance (pixels, < 0 inside) of (x, y) to the outline of the bead's conics swept
 * continuously along the segment: the smallest Sampson distance over the sweep. *t (may be
 * NULL) receives the sweep parameter in [-1, 1] where it is reached. NAN when not predictable. */
double jm_segment_distance(const double Pm[12], const jm_segment *s, double x, double y, double *t);

/* The starting segment of an elongated light from n >= 2 views: the 3D line is where the planes
 * back-projected from each view's highlight axis meet (ellipse e[i] through Pm[i]); its ends are
 * the medians, over the views whose ends are free (ends_ok[i], may be NULL: all), of where the
 * rays of the end caps' centres pass the line (the contour samples' extremes along the axis, the
 * half-width b inside); the bead is a sphere of the median width (b * depth / focal).
 * JM_ERR_GEOMETRY when the planes do not pin a line. */
int jm_segment_init(const double *const *Pm, const jm_ellipse *e, const double *const *samples, const int *ns, const unsigned char *ends_ok,
                    int n, double focal, jm_segment *out);

/* Refines s0 into s on undistorted contour samples of n views (as jm_refine_quadric: Pm[i],
 * ns[i] samples): its length and bead size scaled to them, then a sphere bead, then (normal not
 * NULL) a bead round in the plane of that normal with its own half-thickness along it and the
 * bulge. */
int jm_segment_refine(const double *const *Pm, const double *const *samples, const int *ns, int n, const jm_segment *s0, const double normal[3],
                      int max_iterations, int loss, double loss_scale, jm_segment *s, jm_lsq_summary *sum);

/* RMS of jm_segment_distance over the samples of n views (NAN: none predictable). */
double jm_segment_rms(const double *const *Pm, const double *const *samples, const int *ns, int n, const jm_segment *s);

#endif
