/* Extended lights (issues 17 and 37): a bead quadric swept along a 3D segment, or over a
 * parallelogram (a panel). Its mirrored projection is the union of the bead's conics over the
 * sweep: a capsule whose width follows the bead (the light's size with the surface's roughness),
 * or a rounded quadrilateral. A compact light is the same with no sweep, so every consumer
 * handles the three kinds through one jm_shape. Pure C. */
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
                   * of a tube, brighter in the middle); 0 for a compact light and a panel */
    double g[3];  /* a panel's second half axis: the bead sweeps the parallelogram centre +- h +- g
                   * (its edges four segments); 0 for the other kinds */
} jm_segment;

#define JM_CHAIN_MAX 256

/* A light's predicted highlight in one view: the bead's conics along the segment (one for a
 * compact light; along a panel's four edges, with the quadrilateral of its corners' conic centres
 * filled), and the ellipse with the same centre and second moments as their union. */
typedef struct {
    int n;
    jm_ellipse e[JM_CHAIN_MAX];
    int nq;         /* 4 for a panel: quad is inside the shape too; 0 otherwise */
    double quad[8]; /* (x, y) of its corners in order, undistorted pixels */
    jm_ellipse equiv;
} jm_shape;

bool jm_segment_is_compact(const jm_segment *s);
bool jm_segment_is_panel(const jm_segment *s);
/* Whether undistorted pixel (x, y) is inside the shape: one of its conics or its quadrilateral. */
bool jm_shape_has_point(const jm_shape *sh, double x, double y);
/* Whether (x, y) is inside the shape's quadrilateral (false when it has none). */
bool jm_shape_in_quad(const jm_shape *sh, double x, double y);
/* The bead's centre and the segment's end points (centre -/+ h). */
void jm_segment_ends(const jm_segment *s, double c[3], double a[3], double b[3]);

/* The shape seen by mirrored camera Pm (undistorted pixels): consecutive conics at most
 * `spacing` x the smaller end's minor semi-axis apart (0.5 when spacing <= 0). False when the
 * bead at either end is no ellipse in front of the camera (see jm_predict_has_conic). */
bool jm_segment_shape(const double Pm[12], const jm_segment *s, double spacing, jm_shape *out);

/* Signed distance (pixels, < 0 inside) of (x, y) to the outline of the bead's conics swept
 * continuously along the segment: the smallest Sampson distance over the sweep. *t (may be
 * NULL) receives the sweep parameter in [-1, 1] where it is reached. A panel: the same over its
 * four edges; inside the quadrilateral of its corners the outline lies beyond the nearest edge by
 * the bead's reach across it. NAN when not predictable. */
double jm_segment_distance(const double Pm[12], const jm_segment *s, double x, double y, double *t);

/* The starting segment of an elongated light from n >= 2 views: the 3D line is where the planes
 * back-projected from each view's highlight axis meet (ellipse e[i] through Pm[i]); its ends are
 * the medians, over the views whose ends are free (ends_ok[i], may be NULL: all), of where the
 * rays of the end caps' centres pass the line (the contour samples' extremes along the axis, the
 * half-width b inside); the bead is a sphere of the median width (b * depth / focal).
 * JM_ERR_GEOMETRY when the planes do not pin a line. */
int jm_segment_init(const double *const *Pm, const jm_ellipse *e, const double *const *samples, const int *ns, const unsigned char *ends_ok,
                    int n, double focal, jm_segment *out);

/* The starting panel of a light from n >= 1 views whose bead is near centre c: the views'
 * contour samples back-projected through each mirrored camera Pm[i] onto the plane through c with
 * normal `normal` (a ceiling panel parallel to the surface), their principal directions pooled
 * over the views and each direction's half extent the median over the views; the bead a sphere a
 * tenth of the smaller half extent, the panel's half axes what is left. JM_ERR_GEOMETRY when no
 * view back-projects. */
int jm_panel_init(const double *const *Pm, const double *const *samples, const int *ns, int n, const double c[3], const double normal[3],
                  jm_segment *out);

/* Refines s0 into s on undistorted contour samples of n views (as jm_refine_quadric: Pm[i],
 * ns[i] samples): its length and bead size scaled to them, then a sphere bead, then (normal not
 * NULL) a bead round in the plane of that normal with its own half-thickness along it and the
 * bulge. A panel (s0 one) keeps its two half axes free and no bulge. */
int jm_segment_refine(const double *const *Pm, const double *const *samples, const int *ns, int n, const jm_segment *s0, const double normal[3],
                      int max_iterations, int loss, double loss_scale, jm_segment *s, jm_lsq_summary *sum);

/* Adds to *ss the squared jm_segment_distance of the n points xy (2 each) seen by Pm, and to *cnt
 * how many of them it is predictable at (the shape's sweep set up once for them all). */
void jm_segment_ss(const double Pm[12], const jm_segment *s, const double *xy, int n, double *ss, long *cnt);

/* RMS of jm_segment_distance over the samples of n views (NAN: none predictable). */
double jm_segment_rms(const double *const *Pm, const double *const *samples, const int *ns, int n, const jm_segment *s);

#endif
