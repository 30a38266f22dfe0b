/* jolimas info: a workspace summarised from its files (manifest, frames, plane, lights, the output
 * layouts present), as JSON and as a few lines of text. */
#ifndef JM_INFO_H
#define JM_INFO_H

#include <jansson.h>
#include <stdio.h>

/* The summary of workspace ws (the caller frees *out); JM_ERR_INPUT when ws is not a workspace or
 * one of its files is unreadable. */
int jm_wsinfo_build(const char *ws, json_t **out);
/* The summary as text: one line per item, a line per light and per stage. */
void jm_wsinfo_print(FILE *f, const json_t *o);

#endif
