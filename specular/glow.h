/* Neighbouring highlights' glows. The specular residual a pixel shows is the sum of every light's,
 * while a light's highlight is where its own radiance reaches the specular level; so a dim
 * highlight beside a bright one grows by the bright one's tail, and two close highlights join by a
 * bridge of their summed tails. The tails of all the highlights of a frame are
 * fitted together to the residual around them, each as a profile of its normalised radius, and
 * every pixel's diffuse level is raised by the tails of all the highlights but its own. Pure C. */
#ifndef JM_GLOW_H
#define JM_GLOW_H

#include "conic.h"

/* blobs[0..n-1]: each highlight's ellipse in the frame's pixels (COLMAP convention). white: the
 * frame's 8-bit whiteness (min of B, G, R); diffuse: its diffuse linear whiteness per pixel (NAN
 * where unknown), raised in place. A pixel inside one of the ellipses gets the tails of the
 * highlights it is outside of; a pixel outside all of them, all tails but the largest there.
 * Returns how many pixels were raised by at least 0.01. */
long jm_glow_correct(const unsigned char *white, int W, int H, const jm_ellipse *blobs, int n, float *diffuse);

/* Every highlight's tail at once: the residual (frame - diffuse, linear) of the pixels outside
 * all the ellipses and within 6 of a normalised radius, least squares over piecewise-linear
 * profiles of normalised radius (JM_GLOW_NRINGS nodes from 1 to 5, 0 at 6), then made
 * non-negative and non-increasing outwards. g: n x JM_GLOW_NRINGS. */
#define JM_GLOW_NRINGS 10
int jm_glow_fit(const unsigned char *white, const float *diffuse, int W, int H, const jm_ellipse *blobs, int n, double *g);

/* The tail of profile g at normalised radius rho (>= 1; 0 beyond the last ring). */
double jm_glow_at(const double g[JM_GLOW_NRINGS], double rho);

#endif
