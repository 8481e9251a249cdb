/* evs core: errors, logging, progress, option tables, images, atomic output.
 *
 *   int rc = evs_image_alloc(&img, 320, 240, EVS_PIX_RGB24);
 *   if (rc < 0) return rc;                      // message already recorded
 *   ...
 *   if (bad) return evs_fail(EVS_ERR_FORMAT, "media", "%s: no video stream", path);
 *   ...
 *   evs_image_free(&img);                       // img is NULL afterwards
 *
 * Every failing function records one message where the problem is found and
 * returns a negative code; callers pass the code up unchanged. The CLI prints
 * `evs: <domain>: <message>`.
 */
#ifndef EVS_CORE_H
#define EVS_CORE_H

#include <errno.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

/* ---------------------------------------------------------------- errors */

/* Like AVERROR(e): a negative errno. FFmpeg codes pass through unchanged. */
#define EVS_ERROR(e) (-(e))
#define EVS_MKTAG(a, b, c, d)                                                                      \
    (-(int)((unsigned)(a) | ((unsigned)(b) << 8) | ((unsigned)(c) << 16) | ((unsigned)(d) << 24)))

#define EVS_ERR_NOMEM EVS_ERROR(ENOMEM)
#define EVS_ERR_INVAL EVS_ERROR(EINVAL)
#define EVS_ERR_IO EVS_ERROR(EIO)
#define EVS_ERR_USAGE EVS_MKTAG('E', 'U', 'S', 'G')  /* bad command line: exit 2 */
#define EVS_ERR_RANGE EVS_MKTAG('E', 'R', 'N', 'G')  /* option/parameter out of range */
#define EVS_ERR_FORMAT EVS_MKTAG('E', 'F', 'M', 'T') /* malformed input data */
#define EVS_ERR_UNSUPPORTED EVS_MKTAG('E', 'U', 'N', 'S')
#define EVS_ERR_VERSION EVS_MKTAG('E', 'V', 'E', 'R') /* file from a newer evs */
#define EVS_ERR_CRC EVS_MKTAG('E', 'C', 'R', 'C')
#define EVS_ERR_TRUNCATED EVS_MKTAG('E', 'T', 'R', 'U')
#define EVS_ERR_NOFACE EVS_MKTAG('E', 'F', 'C', 'E')
#define EVS_ERR_LOST EVS_MKTAG('E', 'L', 'O', 'S')     /* tracking lost */
#define EVS_ERR_LAPACK EVS_MKTAG('E', 'L', 'A', 'P')   /* LAPACK info != 0 */
#define EVS_ERR_NOTFOUND EVS_MKTAG('E', 'N', 'F', 'D') /* missing item (stream, tier, symbol) */
#define EVS_ERR_INTERRUPTED EVS_MKTAG('E', 'I', 'N', 'T')

/** Record the error message for this thread: "domain: message".
 *  The first message since evs_error_clear() wins, so the innermost
 *  (most specific) report is the one the user sees.
 *  Kept public: the code-less form CONVENTIONS.md names (test_core). */
void evs_error(const char *domain, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
/** Record a message and return @p code, for `return evs_fail(...)`. */
int evs_fail(int code, const char *domain, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
/** @return the recorded message, or NULL when none. */
const char *evs_error_message(void);
/** Forget the recorded message (after a handled, recoverable failure). */
void evs_error_clear(void);
/** @return static text for an error code (evs, errno or FFmpeg). */
const char *evs_strerror(int code);

/** A copy of one thread's recorded message, for handing an error to another
 *  thread (or keeping it across cleanup that may record its own). */
typedef struct EvsErrorSaved {
    int set;
    char msg[1024];
} EvsErrorSaved;
/** Copy this thread's record into @p out (set = 0 when nothing is recorded). */
void evs_error_save(EvsErrorSaved *out);
/** Make @p saved this thread's record, replacing any; without a saved
 *  message a negative @p code records its evs_strerror() text.
 *  @return @p code, for `return evs_error_restore(&e, rc)`. */
int evs_error_restore(const EvsErrorSaved *saved, int code);

/* --------------------------------------------------------------- logging */

typedef enum { EVS_LOG_QUIET = 0, EVS_LOG_NORMAL = 1, EVS_LOG_VERBOSE = 2 } EvsLogLevel;

void evs_log_set_level(EvsLogLevel level);
EvsLogLevel evs_log_level(void);
/** Progress and notes on stderr; silent under --quiet. */
void evs_info(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
/** Details shown only with --verbose. */
void evs_verbose(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
/** `evs: warning: <domain>: <msg>` on stderr; silent under --quiet. */
void evs_warn(const char *domain, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/* ------------------------------------------------------ CPU dispatch */

/* A function compiled for AVX2 and for the baseline, picked at load time by
 * an ifunc resolver (same results: the clones only vectorise wider). Off
 * under ThreadSanitizer, whose runtime is not up yet when resolvers run.
 * EVS_VECTORISE adds GCC's dynamic cost model (-O2 skips loops of unknown
 * length). */
#if defined(__SANITIZE_THREAD__)
#define EVS_CLONES
#define EVS_CLONES_VECTORISE __attribute__((optimize("vect-cost-model=dynamic")))
#else
#define EVS_CLONES __attribute__((target_clones("avx2", "default")))
#define EVS_CLONES_VECTORISE                                                                       \
    __attribute__((target_clones("avx2", "default"), optimize("vect-cost-model=dynamic")))
#endif

/* -------------------------------------------------------------- progress */

/** Monotonic wall-clock seconds (arbitrary origin), for stage timings. */
double evs_seconds(void);

typedef struct EvsProgress EvsProgress;
/** A progress bar on stderr, drawn only when stderr is a terminal and the
 *  log level is not quiet. @param total number of steps (0 if unknown). */
EvsProgress *evs_progress_new(const char *label, int64_t total);
/** @param done steps completed so far. Redraws at most ~10 times a second. */
void evs_progress_update(EvsProgress *self, int64_t done);
/** Finish the bar (clears the line) and free it; sets *p to NULL. */
void evs_progress_free(EvsProgress **p);

/* Frame rate taken when a source states none: the PAL rate of the GRID
 * recordings and of most corpora this program is used with. */
#define EVS_FPS_FALLBACK 25.0

/* ---------------------------------------------------------- option table */

typedef enum {
    EVS_OPT_FLAG,   /* int*: set to 1 */
    EVS_OPT_INT,    /* int* */
    EVS_OPT_DOUBLE, /* double* */
    EVS_OPT_STRING, /* const char**: points into argv */
} EvsOptType;

/* A table entry; tables are writable because evs_opts_parse records in
 * `given` which options the command line held, so that a command never
 * looks at argv again to tell "not given" from "given the default". */
typedef struct EvsOption {
    const char *name; /* long name, without "--" */
    char short_name;  /* 0 when none */
    EvsOptType type;
    void *dest;
    const char *metavar; /* shown in --help, e.g. "A" */
    const char *help;
    double min, max; /* INT/DOUBLE range, checked when min < max */
    int given;       /* set by evs_opts_parse: times the option appeared */
} EvsOption;

typedef struct EvsCommandSpec {
    const char *name;     /* "synth", or "corpus design" */
    const char *args;     /* positional synopsis, e.g. "MODEL LABELS" */
    const char *summary;  /* one line */
    EvsOption *opts;      /* terminated by an entry with name == NULL */
    int min_pos, max_pos; /* positional count bounds; max_pos < 0: unbounded */
} EvsCommandSpec;

#define EVS_OPTS_HELP_SHOWN 1
/** Parse argv[1..] against the table. --help/-h, --quiet/-q and
 *  --verbose/-v are accepted by every command. "--" ends options.
 *  Sets each option's `given` count.
 *  @param pos receives a malloc'ed array of positional arguments (borrowed
 *         strings); free it with free(). May be NULL if max_pos == 0.
 *  @return 0, EVS_OPTS_HELP_SHOWN after printing help to stdout, or
 *          EVS_ERR_USAGE (unknown option, bad number, value outside
 *          [min,max], wrong positional count). */
int evs_opts_parse(const EvsCommandSpec *spec, int argc, char **argv, const char ***pos, int *npos);
/** Print the usage and option table. */
void evs_opts_help(const EvsCommandSpec *spec, FILE *out);
/** @param dest an option's destination, as in its table entry.
 *  @return nonzero when the last evs_opts_parse saw that option.
 *  Public for commands that bind an option only when given (test_core). */
int evs_opts_given(const EvsCommandSpec *spec, const void *dest);
/** Copy the options given on the command line whose destinations lie in
 *  the struct at @p src (@p size bytes) to the same fields of @p dst, e.g.
 *  onto defaults that depend on another option. */
void evs_opts_copy_given(const EvsCommandSpec *spec, void *dst, const void *src, size_t size);

/* ---------------------------------------------------------------- images */

typedef enum {
    EVS_PIX_GRAY8, /* uint8 */
    EVS_PIX_RGB24, /* uint8 x3, interleaved */
    EVS_PIX_GRAYF, /* float in [0,1] */
    EVS_PIX_RGBF,  /* float x3 in [0,1], interleaved */
} EvsPixFmt;

/* Row-major with a stride in bytes (like FFmpeg's linesize). */
typedef struct EvsImage {
    int width, height, channels;
    EvsPixFmt fmt;
    size_t stride;
    uint8_t *data;
} EvsImage;

#define EVS_IMG_ROW(img, y) ((img)->data + (size_t)(y) * (img)->stride)
#define EVS_IMG_U8(img, x, y, c) (EVS_IMG_ROW(img, y)[(size_t)(x) * (img)->channels + (c)])
#define EVS_IMG_F(img, x, y, c)                                                                    \
    (((float *)EVS_IMG_ROW(img, y))[(size_t)(x) * (img)->channels + (c)])

/** @return channels of a pixel format (1 or 3). */
int evs_pixfmt_channels(EvsPixFmt fmt);
/** @return bytes per sample (1 or 4). */
int evs_pixfmt_bytes(EvsPixFmt fmt);
/** Allocate a zeroed image. @return 0 or EVS_ERR_NOMEM/EVS_ERR_INVAL. */
int evs_image_alloc(EvsImage **out, int width, int height, EvsPixFmt fmt);
/** Deep copy. */
int evs_image_copy(EvsImage **out, const EvsImage *src);
/** Convert between formats (u8<->float, gray<->rgb) into a new image. */
int evs_image_convert_new(EvsImage **out, const EvsImage *src, EvsPixFmt fmt);
void evs_image_free(EvsImage **img);

/** Set one RGB24 pixel; outside the image (or another format) it is a no-op. */
void evs_draw_pixel(EvsImage *img, int x, int y, const uint8_t rgb[3]);
/** Bresenham line between rounded end points, clipped to the image.
 *  @param pen side of the square pen in pixels (1 = thin). */
void evs_draw_line(EvsImage *img, double x0, double y0, double x1, double y1, const uint8_t rgb[3],
                   int pen);
/** The same line drawn with a round pen centred on it, solid or dashed.
 *  @param radius pen radius in pixels (0 = thin, 1 = a 3-pixel plus).
 *  @param dash   dash and gap length in line steps (0 = solid). */
void evs_draw_line_round(EvsImage *img, double x0, double y0, double x1, double y1,
                         const uint8_t rgb[3], int radius, int dash);
/** Filled disc: every pixel within @p radius of the rounded centre, clipped. */
void evs_draw_disc(EvsImage *img, double x, double y, int radius, const uint8_t rgb[3]);

/* --------------------------------------------------------- atomic output */

/** A temporary file beside @p final_path; nothing appears under the final
 *  name until evs_atomic_commit(). Temporaries of live handles are removed
 *  at exit and on SIGINT/SIGTERM, so an interrupted run leaves nothing. */
typedef struct EvsAtomic EvsAtomic;
/** Create the temporary (checks the directory is writable).
 *  @return 0 or a negative code with "domain: path: reason" recorded. */
int evs_atomic_new(EvsAtomic **out, const char *final_path, const char *domain);
/** Check up front, before long work, that @p path could be written (as
 *  evs_atomic_new would), leaving nothing. @return 0 or a negative code. */
int evs_output_check(const char *path, const char *domain);
/** Path of the temporary, for libraries that open by name. */
const char *evs_atomic_path(const EvsAtomic *self);
/** The temporary as a stdio stream, owned by the handle (a second call
 *  gives the same stream): write to it, then evs_atomic_commit() closes
 *  it, and a write error, a failed flush or close (disk full) fails the
 *  commit with "domain: path: write failed" and leaves nothing;
 *  evs_atomic_abort() closes it too.
 *  @param mode fopen's "w" or "wb"
 *  @return 0 or a negative code with the message recorded */
int evs_atomic_file(EvsAtomic *self, FILE **fp, const char *mode);
/** An output folder written whole: files go into a hidden folder beside
 *  @p dir, moved into place by evs_outdir_commit(), replacing a folder an
 *  earlier run wrote (never one holding other files). Interrupted runs
 *  leave nothing: live folders are removed at exit and on signals. */
typedef struct EvsOutDir EvsOutDir;
/** @return 0, or a negative code (dir is a file, or holds files evs did not write). */
int evs_outdir_new(EvsOutDir **out, const char *dir, const char *domain);
/** The folder to write into until commit. */
const char *evs_outdir_path(const EvsOutDir *self);
/** Move the folder into place. @return 0 or a negative code (nothing left behind). */
int evs_outdir_commit(EvsOutDir **self);
/** Remove the folder and all in it; safe on NULL. */
void evs_outdir_abort(EvsOutDir **self);
/** Remember the regular files named in @p argv (a command line): from then
 *  on evs_atomic_new refuses, with EVS_ERR_USAGE, to replace one of them
 *  unless it is named once, by the very path being written. */
void evs_inputs_note(int argc, char *const *argv);
/** @return 1 when @p a and @p b name one file (the same inode, or the same
 *  name in the same directory when neither exists yet), else 0. */
int evs_path_same(const char *a, const char *b);
/** Rename the temporary onto the final name and free the handle. */
int evs_atomic_commit(EvsAtomic **self);
/** Delete the temporary and free the handle; safe on NULL. */
void evs_atomic_abort(EvsAtomic **self);

/** Map a regular, non-empty file read-only with its pages populated in one
 *  call: for files read whole and at once (models, caches) this costs a
 *  fraction of the page faults of reading into fresh memory.
 *  @return 0 with *data and *size set, or -1 (not a regular file, empty, or
 *          the mapping failed; nothing recorded: the caller may read it). */
int evs_file_map(const void **data, size_t *size, const char *path);
/** Undo evs_file_map; safe on NULL. */
void evs_file_unmap(const void *data, size_t size);

/** Bound a cache folder: while the regular files in @p dir whose names
 *  start with one of @p prefixes (NULL-terminated) take more than
 *  @p max_bytes, delete the one used least recently (latest of access and
 *  modification time; evs_cache_touch marks a use). Never fails.
 *  @return the number of files deleted. */
int evs_cache_prune(const char *dir, const char *const *prefixes, size_t max_bytes);
/** Mark a cache file as just used (its times set to now); errors ignored. */
void evs_cache_touch(const char *path);

/* ------------------------------------------------------- plug-in modules */

/* A shared object opened on first use (the C++ adapters), so that commands
 * which never need it do not pay for loading its dependencies. Internal to
 * the families; one static EvsModule per adapter. */
typedef struct EvsModule {
    const char *file;        /* "evs_opencv.so" */
    const char *what;        /* "OpenCV adapter", for messages */
    const char *domain;      /* error domain */
    const char *const *syms; /* nsyms symbol names */
    void **fns;              /* nsyms addresses, filled by the load */
    int nsyms;
    int state;     /* 0 untried, 1 loaded, -1 failed */
    char why[768]; /* the failure, repeated to later callers */
} EvsModule;

/** Open @p mod on first use, searching $EVS_MODULE_DIR, the executable's
 *  directory, its ../lib/evs, the build tree and the install prefix.
 *  Thread-safe. @return 0, or EVS_ERR_UNSUPPORTED with a one-line message
 *  (the same one on every call after a failure). */
int evs__module_load(EvsModule *mod);

/* ------------------------------------------------------------ data files */

/** Resolve a file shipped in models/ (EVS_MODELS_DIR overrides the
 *  compiled-in source tree). @return 0 and the path in buf, or
 *  EVS_ERR_NOTFOUND with a message. */
int evs_data_path(char *buf, size_t bufsize, const char *name);

/** Largest input evs_file_load takes, in bytes. */
#define EVS_FILE_LOAD_MAX ((uint64_t)2 << 30)
/** Read a whole regular file (devices, FIFOs and directories are refused)
 *  into a NUL-terminated malloc'ed buffer.
 *  @return 0 or a negative code with "domain: path: reason" recorded. */
int evs_file_load(char **data, size_t *size, const char *path, const char *domain);

/** @return "0.1.0". */
const char *evs_version(void);

/* ------------------------------------------------ paths, lines, arrays */

/** Base name of @p path: no directory, no last extension ("a/b.c.d" ->
 *  "b.c"; a leading dot is kept). Truncated to @p size. */
void evs_path_base(char *out, size_t size, const char *path);
/** The regular file DIR/BASE.EXT whose evs_path_base() is @p base; with
 *  several, the first in byte order (the one tie rule of every lookup).
 *  @return 1 found (@p out set), 0 none (@p out ""), negative when @p dir
 *          cannot be read (recorded). */
int evs_dir_find_base(char *out, size_t size, const char *dir, const char *base);
/** Next line of a NUL-terminated text buffer, cut in place at its '\n'
 *  (a trailing '\r' removed); *cursor advances, *lineno (if given) counts.
 *  @return the line, or NULL at the end. */
char *evs_line_next(char **cursor, int *lineno);
/** Grow the array @p array (a pointer lvalue) of capacity @p cap (an int
 *  lvalue) so it holds @p need elements; capacity doubles. On failure the
 *  array is untouched.  @return 0 or a negative code (recorded). */
#define EVS_ARRAY_GROW(array, cap, need)                                                           \
    ((need) <= (cap) ? 0 : evs__array_grow(&(array), &(cap), (need), sizeof(*(array))))
int evs__array_grow(void *parray, int *cap, int need, size_t elsize);

#endif
