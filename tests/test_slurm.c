/* Issue 20: jolimas batch --slurm through a real single-node Slurm that this test brings up as
 * root (munged with its own key and socket, slurmctld and slurmd with a slurm.conf it writes,
 * on ports of its own) and stops afterwards: a 3-capture batch all finishes through sbatch; a
 * broken capture fails with its message while the others are left done; a capture cancelled
 * mid-run (scancel) is reported stopped by --status and resumed by re-running the same command. */
#include "testutil.h"

#include "core/status.h"
#include "io/fs.h"
#include "io/json.h"
#include "synth_scene.h"

#include <signal.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

static char tmp[256], conf[512], err[16384];
static int up;

static int sh(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
static int sh(const char *fmt, ...)
{
    char cmd[8192];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(cmd, sizeof cmd, fmt, ap);
    va_end(ap);
    int st = system(cmd);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

static void stop_daemons(void)
{
    static const char *const pids[] = {"slurmd.pid", "slurmctld.pid", "munged.pid"};
    for (int k = 0; k < 3; k++) sh("p=$(cat %s/run/%s 2>/dev/null) && kill $p 2>/dev/null; for i in $(seq 50); do kill -0 $p 2>/dev/null || break; sleep 0.1; done", tmp, pids[k]);
}

/* munged, slurmctld and slurmd, all under tmp; returns a reason when they cannot run here. */
static const char *start_slurm(void)
{
    if (geteuid() != 0) return "not root (the test starts munged, slurmctld and slurmd itself)";
    if (sh("command -v munged > /dev/null && command -v slurmctld > /dev/null && command -v slurmd > /dev/null && command -v sbatch > /dev/null && command -v squeue > /dev/null && command -v scancel > /dev/null") != 0)
        return "Slurm is not installed (apt-get install slurmctld slurmd slurm-client munge)";
    char host[256];
    gethostname(host, sizeof host);
    host[strcspn(host, ".")] = '\0';
    sh("mkdir -p %s/state %s/spool %s/run %s/log && head -c 1024 /dev/urandom > %s/munge.key && chmod 400 %s/munge.key", tmp, tmp, tmp, tmp, tmp, tmp);
    if (sh("munged -f --socket=%s/run/munge.sock --key-file=%s/munge.key --log-file=%s/log/munged.log --pid-file=%s/run/munged.pid "
           "--seed-file=%s/run/munged.seed", tmp, tmp, tmp, tmp, tmp) != 0)
        return "munged did not start";
    int port = 20000 + 2 * (int)(getpid() % 5000);
    snprintf(conf, sizeof conf, "%s/slurm.conf", tmp);
    FILE *f = fopen(conf, "w");
    fprintf(f, "ClusterName=jmtest\nSlurmctldHost=%s(127.0.0.1)\nSlurmUser=root\nSlurmctldPort=%d\nSlurmdPort=%d\nAuthType=auth/munge\n"
               "AuthInfo=socket=%s/run/munge.sock\nStateSaveLocation=%s/state\nSlurmdSpoolDir=%s/spool\nSlurmctldPidFile=%s/run/slurmctld.pid\n"
               "SlurmdPidFile=%s/run/slurmd.pid\nSlurmctldLogFile=%s/log/slurmctld.log\nSlurmdLogFile=%s/log/slurmd.log\n"
               "ProctrackType=proctrack/linuxproc\nTaskPlugin=task/none\nSelectType=select/cons_tres\nSelectTypeParameters=CR_CPU_Memory\n"
               "JobAcctGatherType=jobacct_gather/none\nAccountingStorageType=accounting_storage/none\nMpiDefault=none\nSwitchType=switch/none\n"
               "ReturnToService=2\nSchedulerParameters=sched_interval=1\nKillWait=5\n"
               "NodeName=%s NodeAddr=127.0.0.1 CPUs=2 RealMemory=4000 State=UNKNOWN\nPartitionName=jm Nodes=%s Default=YES MaxTime=INFINITE State=UP\n",
            host, port, port + 1, tmp, tmp, tmp, tmp, tmp, tmp, tmp, host, host);
    fclose(f);
    setenv("SLURM_CONF", conf, 1);
    if (sh("slurmctld -f %s && slurmd -f %s", conf, conf) != 0) return "slurmctld or slurmd did not start";
    up = 1;
    for (int i = 0; i < 100; i++) {
        if (sh("sinfo -h -o %%T 2>/dev/null | grep -q idle") == 0) return NULL;
        usleep(200000);
    }
    return "the node did not come up idle in 20 s (see its logs)";
}

static int setup(void **s)
{
    (void)s;
    jm_test_tmpdir(tmp, sizeof tmp);
    up = 0;
    return 0;
}

static int teardown(void **s)
{
    (void)s;
    if (up) sh("scancel -u root 2>/dev/null; sleep 1");
    stop_daemons();
    unsetenv("SLURM_CONF");
    jm_remove_tree(tmp);
    return 0;
}

static int jm_run(const char *args) { return jm_test_jolimas(tmp, NULL, args, err, sizeof err); }

/* --status's output (stdout) into out. */
static void status(char *out, size_t n)
{
    char p[1024];
    sh("%s/jolimas batch --status %s/root > %s/status.txt 2>/dev/null", JM_BINARY_DIR, tmp, tmp);
    snprintf(p, sizeof p, "%s/status.txt", tmp);
    FILE *f = fopen(p, "r");
    size_t got = f ? fread(out, 1, n - 1, f) : 0;
    out[got] = '\0';
    if (f) fclose(f);
}

/* Waits until Slurm has none of the batch's tasks queued or running (at most `secs`). */
static void drain(int secs)
{
    for (int i = 0; i < 5 * secs; i++) {
        if (sh("test -z \"$(squeue -h -n jolimas-batch -o %%i)\"") == 0) return;
        usleep(200000);
    }
    fail_msg("the batch's tasks still run after %d s", secs);
}

static void render(const char *name, int frames, int w, int h, unsigned long long seed)
{
    jm_synth_opts o;
    char p[1024];
    jm_synth_opts_init(&o);
    o.frames = frames, o.width = w, o.height = h, o.focal = 0.78 * w, o.seed = seed;
    snprintf(p, sizeof p, "%s/%s", tmp, name);
    if (jm_synth_render(&o, p)) fail_msg("%s", jm_last_error());
}

static void append(const char *file, const char *line)
{
    FILE *f = fopen(file, "a");
    fputs(line, f);
    fclose(f);
}

/* The last submission's job id (ROOT/slurm.json). */
static void last_job(char *out, size_t n)
{
    char p[1024];
    json_t *j;
    snprintf(p, sizeof p, "%s/root/slurm.json", tmp);
    if (jm_json_load(p, &j)) fail_msg("%s", jm_last_error());
    json_t *jobs = json_object_get(j, "jobs");
    snprintf(out, n, "%s", json_string_value(json_object_get(json_array_get(jobs, json_array_size(jobs) - 1), "job_id")));
    json_decref(j);
}

/* cap4's manifest: the frames stage's start, once it is done ("" before). */
static void frames_started(char *out, size_t n)
{
    char p[1024];
    json_t *m = NULL;
    out[0] = '\0';
    snprintf(p, sizeof p, "%s/root/cap4/manifest.json", tmp);
    if (!jm_is_file(p) || jm_json_load(p, &m)) return;
    const char *st = json_string_value(jm_json_path(m, "stages.frames.status"));
    if (st && !strcmp(st, "done")) snprintf(out, n, "%s", json_string_value(jm_json_path(m, "stages.frames.started")));
    json_decref(m);
}

static void test_slurm_batch(void **s)
{
    (void)s;
    const char *why = start_slurm();
    if (why) jm_test_skip("%s", why);
    char list[1024], a[4096], out[8192], want[4096];
    for (int k = 1; k <= 3; k++) {
        char name[16];
        snprintf(name, sizeof name, "cap%d", k);
        render(name, 12, 320, 240, (unsigned long long)k);
    }
    snprintf(list, sizeof list, "%s/list.txt", tmp);
    jm_test_write(list, "cap1/images --colmap cap1/gt\ncap2/images --colmap cap2/gt\ncap3/images --colmap cap3/gt\n");
    snprintf(a, sizeof a, "batch %s -o %s/root --slurm --partition jm --time 20 --mem 400M --cpus 1", list, tmp);
    assert_int_equal(jm_run(a), 0);
    assert_non_null(strstr(err, "jolimas: batch: submitted job array "));
    assert_non_null(strstr(err, ": 3 captures ("));
    drain(180);
    status(out, sizeof out);
    assert_string_equal(out, "cap1                     done\ncap2                     done\ncap3                     done\n"
                             "3 captures: 3 done, 0 failed, 0 running, 0 pending\n");
    /* a broken capture: it fails with its message; the finished ones are not submitted again */
    char p[1024];
    snprintf(p, sizeof p, "%s/broken.mp4", tmp);
    jm_test_write(p, "not a video");
    append(list, "broken.mp4\n");
    assert_int_equal(jm_run(a), 0);
    assert_non_null(strstr(err, "jolimas: batch: cap2: done (up to date)\n"));
    assert_non_null(strstr(err, ": 1 capture ("));
    drain(120);
    status(out, sizeof out);
    snprintf(want, sizeof want,
             "cap1                     done\ncap2                     done\ncap3                     done\n"
             "broken                   failed  exit 3: %s/broken.mp4: cannot open video (corrupt, empty or unsupported codec)\n"
             "4 captures: 3 done, 1 failed, 0 running, 0 pending\n",
             tmp);
    assert_string_equal(out, want);
    /* a long capture cancelled mid-run: reported stopped, then resumed where it was */
    render("cap4", 90, 640, 480, 4);
    append(list, "cap4/images --colmap cap4/gt\n");
    assert_int_equal(jm_run(a), 0);
    assert_non_null(strstr(err, ": 2 captures ("));
    char t0[64] = "", job[64];
    for (int i = 0; i < 1200 && !t0[0]; i++) {
        frames_started(t0, sizeof t0);
        usleep(100000);
    }
    assert_true(t0[0]);
    last_job(job, sizeof job);
    assert_int_equal(sh("scancel %s_4", job), 0);
    drain(60);
    status(out, sizeof out);
    assert_non_null(strstr(out, "cap4                     failed  stopped before it finished (cancelled, timed out or killed); run the batch again to resume it\n"));
    assert_int_equal(jm_run(a), 0); /* the same command again: only what is unfinished */
    assert_non_null(strstr(err, ": 2 captures ("));
    drain(300);
    status(out, sizeof out);
    assert_non_null(strstr(out, "cap4                     done\n"));
    assert_non_null(strstr(out, "5 captures: 4 done, 1 failed, 0 running, 0 pending\n"));
    char t1[64];
    frames_started(t1, sizeof t1);
    assert_string_equal(t1, t0); /* resumed: the frames stage was not run again */
    json_t *idx;
    snprintf(p, sizeof p, "%s/root/index.json", tmp);
    assert_int_equal(jm_json_load(p, &idx), 0);
    assert_int_equal((int)jm_json_num(idx, "counts.done"), 4);
    json_decref(idx);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(test_slurm_batch, setup, teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
