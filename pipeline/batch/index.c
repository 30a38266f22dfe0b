/* ROOT/index.json and ROOT/index.html of a batch: every capture with its state and key numbers. */
#include "index.h"

#include "../../core/status.h"
#include "../../io/fs.h"
#include "../../io/json.h"
#include "../report/html.h"
#include "../report/info.h"
#include "../report/report.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* One capture's entry: its state and record, and jolimas info's summary of its workspace with
 * each light's agreement with its detections over the lit frames, from its report. */
static json_t *capture_entry(const jm_batch *b, int i, const int *active)
{
    const jm_bcap *c = &b->caps[i];
    json_t *rec, *e = json_object(), *sum = NULL, *rep = NULL;
    jm_batch_state st = jm_batch_capture_state(b, i, &rec);
    if (active && active[i] >= 0 && st != JM_BATCH_DONE) st = (jm_batch_state)active[i];
    char ws[4400];
    jm_path_fmt(ws, sizeof ws, "%s/%s", b->root, c->name);
    json_object_set_new(e, "name", json_string(c->name));
    json_object_set_new(e, "input", json_string(c->input));
    json_object_set_new(e, "state", json_string(jm_batch_state_names[st]));
    if (rec) {
        json_object_set(e, "exit_code", json_object_get(rec, "exit_code"));
        json_object_set(e, "seconds", json_object_get(rec, "seconds"));
        if (json_object_get(rec, "error")) json_object_set(e, "error", json_object_get(rec, "error"));
    }
    if (jm_is_dir(ws) && jm_wsinfo_build(ws, &sum) == JM_OK) {
        static const char *const keys[] = {"frames", "keyframes", "registered", "lights", "stages"};
        for (int k = 0; k < 5; k++) json_object_set(e, keys[k], json_object_get(sum, keys[k]));
    }
    jm_clear_error();
    if (!jm_report_load(ws, &rep) && rep) {
        json_t *ho = json_array(), *hn = json_array(), *ls = json_object_get(rep, "lights");
        for (size_t k = 0; k < json_array_size(ls); k++) {
            json_array_append(ho, json_object_get(json_array_get(ls, k), "lit_iou_median"));
            json_array_append(hn, json_object_get(json_array_get(ls, k), "lit_frames"));
        }
        json_object_set_new(e, "lit_iou_median", ho);
        json_object_set_new(e, "lit_frames", hn);
        json_object_set_new(e, "report", json_pack("s+", c->name, "/report.html"));
    }
    jm_clear_error();
    json_decref(rec), json_decref(sum), json_decref(rep);
    return e;
}

static void html_row(jm_sbuf *h, const json_t *e)
{
    char eb[4096], eb2[4096];
    const char *st = json_string_value(json_object_get(e, "state"));
    jm_put(h, "<tr class=\"%s\"><td>%s</td><td>%s</td>", st, jm_html(eb, sizeof eb, json_string_value(json_object_get(e, "name"))), st);
    if (json_is_integer(json_object_get(e, "frames")))
        jm_put(h, "<td>%lld (%lld registered)</td>", (long long)json_integer_value(json_object_get(e, "frames")),
               (long long)json_integer_value(json_object_get(e, "registered")));
    else jm_put(h, "<td>-</td>");
    const json_t *ls = json_object_get(e, "lights"), *ho = json_object_get(e, "lit_iou_median"), *hn = json_object_get(e, "lit_frames");
    jm_put(h, "<td>");
    for (size_t k = 0; k < json_array_size(ls); k++) {
        const json_t *v = json_array_get(ho, k);
        jm_put(h, "%s%s", k ? ", " : "", json_string_value(json_object_get(json_array_get(ls, k), "kind")));
        if (json_is_number(v))
            jm_put(h, " (IoU %.3f over %lld lit frames)", json_number_value(v), (long long)json_integer_value(json_array_get(hn, k)));
    }
    jm_put(h, "%s</td>", json_array_size(ls) ? "" : "-");
    if (json_is_number(json_object_get(e, "seconds"))) jm_put(h, "<td>%.1f s</td>", jm_json_num(e, "seconds"));
    else jm_put(h, "<td>-</td>");
    if (json_is_string(json_object_get(e, "error")))
        jm_put(h, "<td class=\"err\">exit %lld: %s (<a href=\"logs/%s.log\">log</a>)</td>", (long long)json_integer_value(json_object_get(e, "exit_code")),
               jm_html(eb, sizeof eb, json_string_value(json_object_get(e, "error"))), jm_html(eb2, sizeof eb2, json_string_value(json_object_get(e, "name"))));
    else if (json_is_string(json_object_get(e, "report")))
        jm_put(h, "<td><a href=\"%s\">report</a></td>", jm_html(eb2, sizeof eb2, json_string_value(json_object_get(e, "report"))));
    else jm_put(h, "<td></td>");
    jm_put(h, "</tr>");
}

int jm_batch_write_index(const jm_batch *b, const int *active)
{
    json_t *caps = json_array();
    int count[4] = {0};
    for (int i = 0; i < b->n; i++) {
        json_t *e = capture_entry(b, i, active);
        for (int s = 0; s < 4; s++) count[s] += !strcmp(json_string_value(json_object_get(e, "state")), jm_batch_state_names[s]);
        json_array_append_new(caps, e);
    }
    json_t *idx = json_pack("{s:i, s:s, s:{s:i, s:i, s:i, s:i}, s:O}", "version", 1, "list", b->list, "counts", "done", count[JM_BATCH_DONE], "failed",
                            count[JM_BATCH_FAILED], "running", count[JM_BATCH_RUNNING], "pending", count[JM_BATCH_PENDING], "captures", caps);
    char p[4200];
    int rc = jm_path_join(p, sizeof p, b->root, "index.json");
    if (!rc) rc = jm_json_save(idx, p);
    jm_sbuf h = {0};
    char eb[4096];
    jm_put(&h, "<!doctype html><html><head><meta charset=\"utf-8\"><title>jolimas batch</title><style>body{font-family:sans-serif;margin:2em}"
               "td,th{padding:2px 8px;text-align:left}tr.failed td{background:#fdd}tr.done td:nth-child(2){color:#080}.err{color:#900}"
               "</style></head><body><h1>jolimas batch</h1><p>%s: %d captures: %d done, %d failed, %d running, %d pending.</p>",
           jm_html(eb, sizeof eb, b->list), b->n, count[JM_BATCH_DONE], count[JM_BATCH_FAILED], count[JM_BATCH_RUNNING], count[JM_BATCH_PENDING]);
    jm_put(&h, "<table id=\"captures\"><tr><th>capture</th><th>state</th><th>frames</th><th>lights</th><th>time</th><th>report or error</th></tr>");
    for (size_t i = 0; i < json_array_size(caps); i++) html_row(&h, json_array_get(caps, i));
    jm_put(&h, "</table></body></html>\n");
    if (!rc) rc = jm_path_join(p, sizeof p, b->root, "index.html");
    if (!rc) rc = h.nomem ? jm_nomem(NULL) : jm_write_file_atomic(p, h.s, h.n);
    free(h.s);
    json_decref(caps), json_decref(idx);
    return rc;
}
