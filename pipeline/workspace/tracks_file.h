/* tracks.json, the lights found where the detections' mirrored rays meet: its one writer and its
 * one reader. */
#ifndef JM_TRACKS_FILE_H
#define JM_TRACKS_FILE_H

#include <stddef.h>

/* A light (or a bright mark fixed to the plane) of the tracks stage: where its rays meet, their
 * support, its height above the plane, and its detections as (frame, detection) pairs. */
typedef struct {
    double point[3];
    int views;
    double spread_deg, rms, height;
    int n;
    int (*dets)[2];
} jm_track;

typedef struct {
    double tolerance; /* the rays' meeting tolerance (world units) */
    int rays;         /* the fitted detections' rays */
    int nlights, nobjects;
    jm_track *lights, *objects; /* lights: renumbered from 0 in this order */
    char model[4096];           /* jolimas predict: the fitted workspace the lights come from ("": none) */
} jm_tracks;

/* Writes ws/tracks.json atomically (jolimas predict: only the model's path and no light). */
int jm_tracks_save(const char *ws, const jm_tracks *t);

/* Reads ws/tracks.json; the caller frees t with jm_tracks_free. */
int jm_tracks_load(const char *ws, jm_tracks *t);
void jm_tracks_free(jm_tracks *t);

#endif
