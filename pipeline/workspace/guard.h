/* A folder jolimas writes into (a `run`/`predict` workspace, a `detect -o` folder): it is new,
 * empty, or one jolimas made (manifest.json); one process writes it at a time (a lock); jolimas
 * removes or replaces only the paths its manifest lists; inputs never lie inside those paths. */
#ifndef JM_GUARD_H
#define JM_GUARD_H

#include <jansson.h>
#include <stddef.h>

/* The file `jolimas eval` writes into a workspace (a root entry). */
extern const char jm_guard_eval_file[];

/* Root entries every workspace owns whatever its stages: manifest.json, config.ini, the lock
 * file, logs/ and eval.json. NULL-terminated. */
extern const char *const jm_guard_root_files[];

/* The longest workspace path accepted: then the path of any workspace entry with a fixed name
 * (jm_ws_path(out, 4096, ws, "nerfstudio/transforms.json")) fits a 4096-byte buffer, and such
 * calls cannot fail; paths with frame names go through the checked helpers. */
#define JM_WS_ROOT_MAX 3072

typedef struct {
    char root[4096]; /* canonical path of the folder, at most JM_WS_ROOT_MAX bytes */
    int lock_fd;     /* -1 when not held */
    int created;     /* jm_guard_open made the folder */
} jm_guard;

/* Opens `path` for `command` ("run" or "detect"; a folder made by one is refused by the other):
 * creates it if it does not exist; accepts an empty folder or one whose manifest.json names the
 * same command; refuses any other non-empty folder with JM_ERR_USAGE, unless `adopt` (then
 * none of jm_guard_root_files may exist in it). Then takes the folder's lock (jolimas.lock, an
 * fcntl write lock released when the process ends however it ends); a folder another process
 * holds is refused with JM_ERR_USAGE naming that process, and so is a path longer than
 * JM_WS_ROOT_MAX. g is valid for jm_guard_close after any
 * return. */
int jm_guard_open(jm_guard *g, const char *path, const char *command, int adopt);

/* Releases the lock. A folder that did not become a workspace (no manifest.json was written) is
 * left as it was found: the lock file is removed, and so is the folder if jm_guard_open made it.
 * Accepts a closed guard. */
void jm_guard_close(jm_guard *g);

/* Whether ws is a jolimas workspace (it holds manifest.json). */
int jm_guard_is_workspace(const char *ws);

/* Loads ws/manifest.json into *m (a new object when there is none); an unreadable one is
 * JM_ERR_INPUT: without it jolimas cannot tell what it wrote. The caller decrefs *m. */
int jm_manifest_load(const char *ws, json_t **m);
int jm_manifest_save(const char *ws, const json_t *m);

/* JM_ERR_USAGE if canonical `input` is ws/rel or lies below it for a rel in `rels`
 * (NULL-terminated): the message names the input by `label` (e.g. "INPUT", "-c") and the
 * workspace path that would be rewritten. */
int jm_guard_check_input(const char *ws, const char *const *rels, const char *input, const char *label);

/* Every existing path among and below the workspace-relative `rels`, relative to ws, into *out
 * as a sorted JSON array of strings (the caller decrefs it). Symbolic links are listed, never
 * followed. A name that is not UTF-8 is JM_ERR_INPUT. */
int jm_guard_scan(const char *ws, const char *const *rels, json_t **out);

/* JM_ERR_USAGE naming the first path among and below `rels` that is not in `owned` (a sorted
 * JSON array of relative paths); empty folders do not count. JM_OK if there is none. */
int jm_guard_check_owned(const char *ws, const char *const *rels, const json_t *owned);

/* Removes the relative paths of `owned` from ws, deepest first: files and links are unlinked
 * (a link's target is never touched), folders removed once empty; a missing path is fine. */
int jm_guard_remove_owned(const char *ws, const json_t *owned);

/* After a step that wrote at `rels` (which were clean when it started): when step_rc is JM_OK,
 * *paths gets the sorted list of what is there now; otherwise what is there is removed (no
 * partial output; the step's message is kept) and *paths is an empty array. Returns step_rc,
 * or the scan's own failure (a name that is not UTF-8: then nothing is removed). The caller
 * decrefs *paths. */
int jm_guard_settle(const char *ws, const char *const *rels, int step_rc, json_t **paths);

/* Removes temp files left by a killed write of the root entries `names` (NULL-terminated), and only
 * those: ours (`<name>.tmp.XXXXXX`) and OpenEXR's (`tmp.<pid><name>`). */
void jm_guard_remove_root_temps(const char *ws, const char *const *names);

#endif
