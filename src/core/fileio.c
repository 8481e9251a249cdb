/* Atomic output (temporary + rename, removed on exit or signal), data-file
 * lookup in models/, and whole-file reads. */
#include "evs_core.h"

#include <dirent.h>
#include <fcntl.h>
#include <limits.h>
#include <pthread.h>
#include <signal.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>

struct EvsAtomic {
    char final_path[PATH_MAX];
    char tmp_path[PATH_MAX];
    const char *domain;
    int direct; /* a character device or FIFO, written in place */
    FILE *fp;   /* evs_atomic_file's stream, closed by commit or abort */
    EvsAtomic *next;
};

struct EvsOutDir {
    char final_path[PATH_MAX];
    char tmp_path[PATH_MAX];
    const char *domain;
    EvsOutDir *next;
};

static pthread_mutex_t live_lock = PTHREAD_MUTEX_INITIALIZER;
static EvsAtomic *live;
static EvsOutDir *live_dirs;
static int handlers_installed;

/* Remove a folder evs made, with what is in it (two levels: the report's
 * masks/). Only async-signal-safe calls (getdents64, unlinkat): the signal
 * handler uses it too. */
static void rm_tree_at(int parent, const char *name, int depth)
{
    int fd = openat(parent, name, O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
    if (fd >= 0) {
        char buf[4096];
        long n;
        while ((n = syscall(SYS_getdents64, fd, buf, sizeof(buf))) > 0)
            for (long off = 0; off < n;) {
                struct linux_dirent64 {
                    uint64_t ino;
                    int64_t off;
                    unsigned short reclen;
                    unsigned char type;
                    char name[];
                } *e = (struct linux_dirent64 *)(buf + off);
                off += e->reclen;
                if (!strcmp(e->name, ".") || !strcmp(e->name, ".."))
                    continue;
                if (e->type == DT_DIR && depth > 0)
                    rm_tree_at(fd, e->name, depth - 1);
                else
                    unlinkat(fd, e->name, 0);
            }
        close(fd);
    }
    unlinkat(parent, name, AT_REMOVEDIR);
}

static void rm_tree(const char *path)
{
    rm_tree_at(AT_FDCWD, path, 2);
}

static void unlink_live(void)
{
    /* Only async-signal-safe calls here: the handler uses it too. */
    for (EvsAtomic *a = live; a; a = a->next)
        unlink(a->tmp_path);
    for (EvsOutDir *d = live_dirs; d; d = d->next)
        rm_tree(d->tmp_path);
}

static void on_signal(int sig)
{
    unlink_live();
    signal(sig, SIG_DFL);
    raise(sig);
}

static void install_handlers(void)
{
    if (handlers_installed)
        return;
    handlers_installed = 1;
    atexit(unlink_live);
    signal(SIGINT, on_signal);
    signal(SIGTERM, on_signal);
    signal(SIGHUP, on_signal);
}

/* The files named on the command line, by inode: an output must not
 * replace one of them. */
typedef struct NamedFile {
    dev_t dev;
    ino_t ino;
    const char *name;
} NamedFile;
static NamedFile *named;
static int nnamed;

void evs_inputs_note(int argc, char *const *argv)
{
    free(named);
    named = NULL;
    nnamed = 0;
    if (argc <= 0 || !(named = calloc((size_t)argc, sizeof(*named))))
        return;
    for (int i = 0; i < argc; i++) {
        const char *t = argv[i];
        /* --opt=FILE names a file too */
        if (t[0] == '-' && t[1] == '-' && strchr(t, '='))
            t = strchr(t, '=') + 1;
        struct stat st;
        if (stat(t, &st) == 0 && S_ISREG(st.st_mode))
            named[nnamed++] = (NamedFile){st.st_dev, st.st_ino, t};
    }
}

/* @return 1 when writing @p path (an existing regular file) would replace a
 * file named on the command line as an input: one named under another name,
 * or this name given more than once (once as the input, once as -o). */
static int is_named_input(const char *path, const struct stat *st)
{
    int same = 0, spelled = 0;
    for (int i = 0; i < nnamed; i++)
        if (named[i].dev == st->st_dev && named[i].ino == st->st_ino) {
            same++;
            spelled += !strcmp(named[i].name, path);
        }
    return same > 0 && !(same == 1 && spelled == 1);
}

int evs_path_same(const char *a, const char *b)
{
    struct stat sa, sb;
    int ea = stat(a, &sa) == 0, eb = stat(b, &sb) == 0;
    if (ea && eb)
        return sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
    if (ea != eb)
        return 0;
    /* Neither exists yet: the same name in the same directory. */
    const char *na = strrchr(a, '/'), *nb = strrchr(b, '/');
    na = na ? na + 1 : a;
    nb = nb ? nb + 1 : b;
    if (strcmp(na, nb))
        return 0;
    char da[PATH_MAX], db[PATH_MAX], ra[PATH_MAX], rb[PATH_MAX];
    snprintf(da, sizeof(da), "%.*s", na > a ? (int)(na - a) : 1, na > a ? a : ".");
    snprintf(db, sizeof(db), "%.*s", nb > b ? (int)(nb - b) : 1, nb > b ? b : ".");
    return realpath(da, ra) && realpath(db, rb) && !strcmp(ra, rb);
}

int evs_atomic_new(EvsAtomic **out, const char *final_path, const char *domain)
{
    *out = NULL;
    if (!domain)
        domain = "output";
    if (!final_path || !*final_path)
        return evs_fail(EVS_ERR_INVAL, domain, "empty output path");
    EvsAtomic *a = calloc(1, sizeof(*a));
    if (!a)
        return evs_fail(EVS_ERR_NOMEM, domain, "out of memory");
    a->domain = domain;
    if (snprintf(a->final_path, sizeof(a->final_path), "%s", final_path) >=
        (int)sizeof(a->final_path)) {
        free(a);
        return evs_fail(EVS_ERR_INVAL, domain, "%s: path too long", final_path);
    }
    struct stat st;
    if (lstat(final_path, &st) == 0 && S_ISLNK(st.st_mode)) {
        /* Replace the link's target, not the link. */
        char real[PATH_MAX];
        if (!realpath(final_path, real)) {
            int e = errno;
            free(a);
            return evs_fail(EVS_ERROR(e), domain, "%s: symbolic link to nowhere: %s", final_path,
                            strerror(e));
        }
        snprintf(a->final_path, sizeof(a->final_path), "%s", real);
    }
    if (stat(a->final_path, &st) == 0 && S_ISREG(st.st_mode) && is_named_input(final_path, &st)) {
        free(a);
        return evs_fail(EVS_ERR_USAGE, domain, "%s: is also an input; refusing to overwrite it",
                        final_path);
    }
    if (stat(a->final_path, &st) == 0 && !S_ISREG(st.st_mode)) {
        if (S_ISDIR(st.st_mode)) {
            free(a);
            return evs_fail(EVS_ERR_INVAL, domain, "%s: is a directory", final_path);
        }
        if (!S_ISCHR(st.st_mode) && !S_ISFIFO(st.st_mode)) {
            free(a);
            return evs_fail(EVS_ERR_INVAL, domain, "%s: not a regular file, device or FIFO",
                            final_path);
        }
        /* A rename would replace the device node itself (/dev/null as root):
         * write such targets in place and never unlink them. */
        a->direct = 1;
        snprintf(a->tmp_path, sizeof(a->tmp_path), "%s", a->final_path);
        *out = a;
        return 0;
    }
    /* Keep the temporary in the target directory so rename() is atomic. */
    const char *slash = strrchr(a->final_path, '/');
    const char *base = slash ? slash + 1 : a->final_path;
    int dirlen = (int)(base - a->final_path);
    /* A legal name near NAME_MAX has no room for the suffix: use a short
     * hidden temporary in the same directory instead. */
    int n = strlen(base) + 12 <= NAME_MAX
                ? snprintf(a->tmp_path, sizeof(a->tmp_path), "%s.part-XXXXXX", a->final_path)
                : snprintf(a->tmp_path, sizeof(a->tmp_path), "%.*s.evs.part-XXXXXX", dirlen,
                           a->final_path);
    if (n < 0 || n >= (int)sizeof(a->tmp_path)) {
        free(a);
        return evs_fail(EVS_ERR_INVAL, domain, "%s: path too long", final_path);
    }
    int fd = mkstemp(a->tmp_path);
    if (fd < 0) {
        int e = errno;
        free(a);
        return evs_fail(EVS_ERROR(e), domain, "%s: cannot write: %s", final_path, strerror(e));
    }
    close(fd);
    pthread_mutex_lock(&live_lock);
    install_handlers();
    a->next = live;
    live = a;
    pthread_mutex_unlock(&live_lock);
    *out = a;
    return 0;
}

int evs_output_check(const char *path, const char *domain)
{
    EvsAtomic *a = NULL;
    int rc = evs_atomic_new(&a, path, domain);
    evs_atomic_abort(&a);
    return rc;
}

const char *evs_atomic_path(const EvsAtomic *a)
{
    return a ? a->tmp_path : NULL;
}

int evs_atomic_file(EvsAtomic *self, FILE **fp, const char *mode)
{
    *fp = NULL;
    if (!self->fp && !(self->fp = fopen(self->tmp_path, mode)))
        return evs_fail(EVS_ERROR(errno), self->domain, "%s: cannot write: %s", self->final_path,
                        strerror(errno));
    *fp = self->fp;
    return 0;
}

/* The stream's writes are checked once, here: a failed fprintf or fwrite
 * leaves the error flag set, and a full disk may show only at the flush. */
static int close_file(EvsAtomic *a)
{
    if (!a->fp)
        return 0;
    int bad = ferror(a->fp), cl = fclose(a->fp);
    a->fp = NULL;
    return bad || cl ? evs_fail(EVS_ERR_IO, a->domain, "%s: write failed", a->final_path) : 0;
}

static void unregister(EvsAtomic *a)
{
    pthread_mutex_lock(&live_lock);
    for (EvsAtomic **p = &live; *p; p = &(*p)->next)
        if (*p == a) {
            *p = a->next;
            break;
        }
    pthread_mutex_unlock(&live_lock);
}

int evs_atomic_commit(EvsAtomic **pa)
{
    EvsAtomic *a = *pa;
    int rc = 0;
    if (!a)
        return EVS_ERR_INVAL;
    if ((rc = close_file(a)) < 0) {
        evs_atomic_abort(pa);
        return rc;
    }
    if (a->direct) {
        free(a);
        *pa = NULL;
        return 0;
    }
    /* mkstemp makes 0600 files; outputs should get the usual umask mode. */
    mode_t um = umask(0);
    umask(um);
    chmod(a->tmp_path, 0666 & ~um);
    if (rename(a->tmp_path, a->final_path) < 0) {
        int e = errno;
        rc = evs_fail(EVS_ERROR(e), a->domain, "%s: cannot rename into place: %s", a->final_path,
                      strerror(e));
        unlink(a->tmp_path);
    }
    unregister(a);
    free(a);
    *pa = NULL;
    return rc;
}

void evs_atomic_abort(EvsAtomic **pa)
{
    if (!pa || !*pa)
        return;
    if ((*pa)->fp)
        fclose((*pa)->fp), (*pa)->fp = NULL;
    if ((*pa)->direct) {
        free(*pa);
        *pa = NULL;
        return;
    }
    unlink((*pa)->tmp_path);
    unregister(*pa);
    free(*pa);
    *pa = NULL;
}

/* Marks a folder evs wrote whole, which a later run may replace. */
#define OUTDIR_MARK ".evs-output"

static int dir_is_empty(const char *path)
{
    DIR *d = opendir(path);
    if (!d)
        return 0;
    struct dirent *e;
    int n = 0;
    while ((e = readdir(d)))
        n += strcmp(e->d_name, ".") && strcmp(e->d_name, "..");
    closedir(d);
    return n == 0;
}

int evs_outdir_new(EvsOutDir **out, const char *dir, const char *domain)
{
    *out = NULL;
    if (!domain)
        domain = "output";
    if (!dir || !*dir)
        return evs_fail(EVS_ERR_INVAL, domain, "empty output folder name");
    EvsOutDir *d = calloc(1, sizeof(*d));
    if (!d)
        return evs_fail(EVS_ERR_NOMEM, domain, "out of memory");
    d->domain = domain;
    int n = snprintf(d->final_path, sizeof(d->final_path), "%s", dir);
    while (n > 1 && d->final_path[n - 1] == '/')
        d->final_path[--n] = 0;
    struct stat st;
    char mark[PATH_MAX + 16];
    snprintf(mark, sizeof(mark), "%s/" OUTDIR_MARK, d->final_path);
    int rc = 0;
    if (stat(d->final_path, &st) == 0) {
        /* Another run's frames would mix with ours: a folder is replaced
         * whole, and only one evs wrote (or an empty one). */
        if (!S_ISDIR(st.st_mode))
            rc = evs_fail(EVS_ERR_INVAL, domain, "%s: exists and is not a folder", dir);
        else if (access(mark, F_OK) != 0 && !dir_is_empty(d->final_path))
            rc = evs_fail(EVS_ERR_INVAL, domain,
                          "%s: folder holds files evs did not write; give a new or empty folder",
                          dir);
    }
    if (rc == 0 && snprintf(d->tmp_path, sizeof(d->tmp_path), "%s.evs-tmp-XXXXXX", d->final_path) >=
                       (int)sizeof(d->tmp_path))
        rc = evs_fail(EVS_ERR_INVAL, domain, "%s: path too long", dir);
    if (rc == 0 && !mkdtemp(d->tmp_path))
        rc = evs_fail(EVS_ERROR(errno), domain, "%s: cannot create a folder beside it: %s", dir,
                      strerror(errno));
    if (rc < 0) {
        free(d);
        return rc;
    }
    pthread_mutex_lock(&live_lock);
    install_handlers();
    d->next = live_dirs;
    live_dirs = d;
    pthread_mutex_unlock(&live_lock);
    *out = d;
    return 0;
}

const char *evs_outdir_path(const EvsOutDir *d)
{
    return d ? d->tmp_path : NULL;
}

static void outdir_unregister(EvsOutDir *d)
{
    pthread_mutex_lock(&live_lock);
    for (EvsOutDir **p = &live_dirs; *p; p = &(*p)->next)
        if (*p == d) {
            *p = d->next;
            break;
        }
    pthread_mutex_unlock(&live_lock);
}

int evs_outdir_commit(EvsOutDir **pd)
{
    EvsOutDir *d = *pd;
    if (!d)
        return EVS_ERR_INVAL;
    int rc = 0;
    char mark[PATH_MAX + 16], old[PATH_MAX + 16];
    snprintf(mark, sizeof(mark), "%s/" OUTDIR_MARK, d->tmp_path);
    int fd = open(mark, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
    if (fd >= 0)
        close(fd);
    mode_t um = umask(0);
    umask(um);
    chmod(d->tmp_path, 0777 & ~um);
    struct stat st;
    old[0] = 0;
    if (stat(d->final_path, &st) == 0) {
        /* The earlier run's folder steps aside, then goes. */
        snprintf(old, sizeof(old), "%s.evs-old-XXXXXX", d->final_path);
        if (!mkdtemp(old) || rename(d->final_path, old) < 0) {
            rc = evs_fail(EVS_ERROR(errno), d->domain, "%s: cannot replace: %s", d->final_path,
                          strerror(errno));
            if (old[0])
                rmdir(old);
            old[0] = 0;
        }
    }
    if (rc == 0 && rename(d->tmp_path, d->final_path) < 0) {
        rc = evs_fail(EVS_ERROR(errno), d->domain, "%s: cannot move into place: %s", d->final_path,
                      strerror(errno));
        if (old[0] && rename(old, d->final_path) == 0)
            old[0] = 0;
    }
    if (rc < 0)
        rm_tree(d->tmp_path);
    if (old[0])
        rm_tree(old);
    outdir_unregister(d);
    free(d);
    *pd = NULL;
    return rc;
}

void evs_outdir_abort(EvsOutDir **pd)
{
    if (!pd || !*pd)
        return;
    rm_tree((*pd)->tmp_path);
    outdir_unregister(*pd);
    free(*pd);
    *pd = NULL;
}

int evs_data_path(char *buf, size_t n, const char *name)
{
    const char *dirs[3] = {getenv("EVS_MODELS_DIR"), EVS_SOURCE_DIR "/models", NULL};
    for (int i = 0; i < 2; i++) {
        if (!dirs[i] || !*dirs[i])
            continue;
        snprintf(buf, n, "%s/%s", dirs[i], name);
        if (access(buf, R_OK) == 0)
            return 0;
    }
    return evs_fail(EVS_ERR_NOTFOUND, "data", "%s: not found in models/ (set EVS_MODELS_DIR)",
                    name);
}

int evs_file_load(char **data, size_t *size, const char *path, const char *domain)
{
    *data = NULL;
    if (size)
        *size = 0;
    /* O_NONBLOCK: a FIFO with no writer must not hang the open. */
    int fd = open(path, O_RDONLY | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0)
        return evs_fail(EVS_ERROR(errno), domain, "%s: %s", path, strerror(errno));
    struct stat st;
    if (fstat(fd, &st) < 0) {
        int e = errno;
        close(fd);
        return evs_fail(EVS_ERROR(e), domain, "%s: %s", path, strerror(e));
    }
    /* The size is read up front: devices (/dev/zero) and pipes have none and
     * would be read without end. */
    if (!S_ISREG(st.st_mode)) {
        close(fd);
        return evs_fail(EVS_ERR_INVAL, domain, "%s: %s", path,
                        S_ISDIR(st.st_mode) ? "is a directory, not a file" : "not a regular file");
    }
    if ((uint64_t)st.st_size > EVS_FILE_LOAD_MAX) {
        close(fd);
        return evs_fail(EVS_ERR_RANGE, domain, "%s: %.1f GB, more than the %.0f GB an input may be",
                        path, st.st_size / 1e9, EVS_FILE_LOAD_MAX / 1e9);
    }
    size_t len = (size_t)st.st_size, got = 0;
    char *buf = malloc(len + 1);
    if (!buf) {
        close(fd);
        return evs_fail(EVS_ERR_NOMEM, domain, "%s: out of memory", path);
    }
    while (got < len) {
        ssize_t n = read(fd, buf + got, len - got);
        if (n < 0 && errno == EINTR)
            continue;
        if (n < 0) {
            int e = errno;
            free(buf);
            close(fd);
            return evs_fail(EVS_ERROR(e), domain, "%s: read error: %s", path, strerror(e));
        }
        if (n == 0)
            break; /* shrank while read: keep what is there */
        got += (size_t)n;
    }
    close(fd);
    buf[got] = 0;
    *data = buf;
    if (size)
        *size = got;
    return 0;
}

typedef struct CacheFile {
    char name[256];
    size_t bytes;
    time_t used;
} CacheFile;

static int cmp_used(const void *a, const void *b)
{
    const CacheFile *x = a, *y = b;
    if (x->used != y->used)
        return x->used < y->used ? -1 : 1;
    return strcmp(x->name, y->name);
}

void evs_cache_touch(const char *path)
{
    (void)utimensat(AT_FDCWD, path, NULL, 0);
}

static int has_prefix(const char *name, const char *const *prefixes)
{
    for (int i = 0; prefixes && prefixes[i]; i++)
        if (!strncmp(name, prefixes[i], strlen(prefixes[i])))
            return 1;
    return 0;
}

int evs_cache_prune(const char *dir, const char *const *prefixes, size_t max_bytes)
{
    DIR *d = opendir(dir);
    if (!d)
        return 0;
    CacheFile *v = NULL;
    int n = 0, cap = 0;
    size_t total = 0;
    struct dirent *e;
    while ((e = readdir(d))) {
        char path[PATH_MAX];
        struct stat st;
        if (!has_prefix(e->d_name, prefixes) || strlen(e->d_name) >= sizeof(v->name))
            continue;
        snprintf(path, sizeof(path), "%s/%s", dir, e->d_name);
        if (stat(path, &st) != 0 || !S_ISREG(st.st_mode))
            continue;
        if (EVS_ARRAY_GROW(v, cap, n + 1) < 0)
            break; /* prune what was listed */
        snprintf(v[n].name, sizeof(v[n].name), "%s", e->d_name);
        v[n].bytes = (size_t)st.st_size;
        v[n].used = st.st_atime > st.st_mtime ? st.st_atime : st.st_mtime;
        total += v[n++].bytes;
    }
    closedir(d);
    int removed = 0;
    if (total > max_bytes && n > 0) {
        qsort(v, (size_t)n, sizeof(*v), cmp_used);
        for (int i = 0; i < n && total > max_bytes; i++) {
            char path[PATH_MAX];
            snprintf(path, sizeof(path), "%s/%s", dir, v[i].name);
            if (unlink(path) == 0)
                total -= v[i].bytes, removed++;
        }
    }
    free(v);
    return removed;
}

int evs_file_map(const void **data, size_t *size, const char *path)
{
    int fd = open(path, O_RDONLY | O_NONBLOCK | O_CLOEXEC); /* a FIFO must not block */
    if (fd < 0)
        return -1;
    struct stat st;
    void *map = MAP_FAILED;
    if (fstat(fd, &st) == 0 && S_ISREG(st.st_mode) && st.st_size > 0)
        map = mmap(NULL, (size_t)st.st_size, PROT_READ, MAP_PRIVATE | MAP_POPULATE, fd, 0);
    close(fd);
    if (map == MAP_FAILED)
        return -1;
    *data = map;
    *size = (size_t)st.st_size;
    return 0;
}

void evs_file_unmap(const void *data, size_t size)
{
    if (data)
        munmap((void *)data, size);
}
