/* Core: option tables, error recording, atomic output, image conversion,
 * raster drawing. */
#include "check.h"
#include "evs_core.h"

#include <fcntl.h>
#include <pthread.h>
#include <stdint.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

static int flag, num = 7;
static double alpha = 0.5;
static const char *out;
/* a struct whose fields the table binds, for evs_opts_copy_given */
typedef struct Knobs {
    int k;
    double x;
    const char *name;
    int unbound;
} Knobs;
static Knobs kn = {1, 2.5, "two", 9};
static EvsOption opts[] = {
    {"flag", 'f', EVS_OPT_FLAG, &flag, NULL, "a flag", 0, 0, 0},
    {"num", 'n', EVS_OPT_INT, &num, "N", "an int", 1, 10, 0},
    {"alpha", 0, EVS_OPT_DOUBLE, &alpha, "A", "emphasis", 0, 1, 0},
    {"output", 'o', EVS_OPT_STRING, &out, "FILE", "output", 0, 0, 0},
    {"k", 0, EVS_OPT_INT, &kn.k, "K", "a knob (default: the mode's)", -5, 5, 0},
    {"x", 0, EVS_OPT_DOUBLE, &kn.x, "X", "another knob", 0, 0, 0},
    {"name", 0, EVS_OPT_STRING, &kn.name, "S", "a named knob", 0, 0, 0},
    {NULL, 0, 0, NULL, NULL, NULL, 0, 0, 0},
};
static const EvsCommandSpec spec = {"test", "POS...", "a test command", opts, 1, 2};

static int parse(int argc, char **argv, const char ***pos, int *npos)
{
    evs_error_clear();
    return evs_opts_parse(&spec, argc, argv, pos, npos);
}

static void test_options(void)
{
    const char **pos = NULL;
    int np = 0;
    char *a1[] = {"test", "-f", "--num", "3", "--alpha=0.25", "x", "-o", "out.mp4", "y"};
    EVS_CHECK(parse(9, a1, &pos, &np) == 0);
    EVS_CHECK(flag == 1 && num == 3 && alpha == 0.25);
    EVS_CHECK(out && !strcmp(out, "out.mp4"));
    EVS_CHECK(np == 2 && !strcmp(pos[0], "x") && !strcmp(pos[1], "y"));
    free(pos);

    /* A value outside the table's range is a usage error (exit 2) naming
     * the option and the range; the destination keeps its value. */
    char *a2[] = {"test", "--alpha", "1.5", "x"};
    EVS_CHECK(parse(4, a2, &pos, &np) == EVS_ERR_USAGE);
    EVS_CHECK(evs_error_message() && strstr(evs_error_message(), "--alpha: 1.5 is outside [0, 1]"));
    EVS_CHECK(alpha == 0.25);
    char *a2b[] = {"test", "--num", "11", "x"};
    EVS_CHECK(parse(4, a2b, &pos, &np) == EVS_ERR_USAGE);
    EVS_CHECK(evs_error_message() && strstr(evs_error_message(), "--num: 11 is outside [1, 10]"));
    EVS_CHECK(num == 3);
    char *a2c[] = {"test", "--num=1", "--alpha", "1", "x"}; /* the bounds themselves are in */
    EVS_CHECK(parse(5, a2c, &pos, &np) == 0 && num == 1 && alpha == 1);
    free(pos);
    /* A subnormal is a number (in range here); beyond the doubles is too
     * large, not "not a number"; a 309-digit value is clipped in the message. */
    char *as[] = {"test", "--alpha", "1e-310", "x"};
    EVS_CHECK(parse(4, as, &pos, &np) == 0 && alpha > 0 && alpha < 1e-300);
    free(pos);
    char *ab[] = {"test", "--alpha", "1e999", "x"};
    EVS_CHECK(parse(4, ab, &pos, &np) == EVS_ERR_USAGE && strstr(evs_error_message(), "too large"));
    char digits[400];
    memset(digits, '9', 309);
    digits[309] = 0;
    char *ad[] = {"test", "--alpha", digits, "x"};
    EVS_CHECK(parse(4, ad, &pos, &np) == EVS_ERR_USAGE);
    EVS_CHECK_MSG(strlen(evs_error_message()) < 160 && strstr(evs_error_message(), "..."), "%s",
                  evs_error_message());
    char *a3[] = {"test", "--bogus", "x"};
    EVS_CHECK(parse(3, a3, &pos, &np) == EVS_ERR_USAGE);
    char *a4[] = {"test", "--num", "abc", "x"};
    EVS_CHECK(parse(4, a4, &pos, &np) == EVS_ERR_USAGE);
    char *a5[] = {"test"};
    EVS_CHECK(parse(1, a5, &pos, &np) == EVS_ERR_USAGE);
    char *a6[] = {"test", "a", "b", "c"};
    EVS_CHECK(parse(4, a6, &pos, &np) == EVS_ERR_USAGE);
    char *a7[] = {"test", "--num"};
    EVS_CHECK(parse(2, a7, &pos, &np) == EVS_ERR_USAGE);
    /* A negative number is a positional, "--" ends options. */
    char *a8[] = {"test", "-3", "--", "--flag"};
    EVS_CHECK(parse(4, a8, &pos, &np) == 0 && np == 2 && !strcmp(pos[1], "--flag"));
    free(pos);
    char *a9[] = {"test", "--quiet", "x"};
    EVS_CHECK(parse(3, a9, &pos, &np) == 0 && evs_log_level() == EVS_LOG_QUIET);
    free(pos);
    evs_log_set_level(EVS_LOG_NORMAL);
}

/* `given` tells "given the default value" from "not given", and each parse
 * starts afresh. */
static void test_options_given(void)
{
    const char **pos = NULL;
    int np = 0;
    num = 7;
    char *a1[] = {"test", "--num", "7", "-f", "--k", "-2", "x"};
    EVS_CHECK(parse(7, a1, &pos, &np) == 0);
    free(pos);
    EVS_CHECK(evs_opts_given(&spec, &num) && evs_opts_given(&spec, &flag));
    EVS_CHECK(evs_opts_given(&spec, &kn.k) && kn.k == -2);
    EVS_CHECK(!evs_opts_given(&spec, &alpha) && !evs_opts_given(&spec, &kn.x));
    EVS_CHECK(!evs_opts_given(&spec, &kn.unbound)); /* in no table entry */

    /* Only the given fields of the struct are copied onto other defaults;
     * options bound outside it (num, flag) are left alone. */
    Knobs mode = {4, 8.0, "mode", 3};
    evs_opts_copy_given(&spec, &mode, &kn, sizeof(kn));
    EVS_CHECK(mode.k == -2 && mode.x == 8.0 && !strcmp(mode.name, "mode") && mode.unbound == 3);
    char *a2[] = {"test", "--x=0.5", "--name", "n", "x"};
    EVS_CHECK(parse(5, a2, &pos, &np) == 0);
    free(pos);
    EVS_CHECK(!evs_opts_given(&spec, &num) && !evs_opts_given(&spec, &kn.k));
    mode = (Knobs){4, 8.0, "mode", 3};
    evs_opts_copy_given(&spec, &mode, &kn, sizeof(kn));
    EVS_CHECK(mode.k == 4 && mode.x == 0.5 && !strcmp(mode.name, "n") && mode.unbound == 3);
    /* An option whose value is refused is not marked given. */
    char *a3[] = {"test", "--k", "6", "x"};
    EVS_CHECK(parse(4, a3, &pos, &np) == EVS_ERR_USAGE && !evs_opts_given(&spec, &kn.k));
}

/* --help lists every option with its range and the default it starts from,
 * unless the help text states the default itself. */
static void test_options_help(void)
{
    char *buf = NULL;
    size_t n = 0;
    FILE *f = open_memstream(&buf, &n);
    EVS_CHECK(f != NULL);
    if (!f)
        return;
    num = 7;
    alpha = 0.5;
    evs_opts_help(&spec, f);
    fclose(f);
    EVS_CHECK(strstr(buf, "usage: evs test [options] POS...") != NULL);
    EVS_CHECK(strstr(buf, "-n, --num N") && strstr(buf, "an int [1..10] (default 7)"));
    EVS_CHECK(strstr(buf, "emphasis [0..1] (default 0.5)") != NULL);
    EVS_CHECK(strstr(buf, "a knob (default: the mode's) [-5..5]\n") != NULL);
    EVS_CHECK(strstr(buf, "another knob (default") && !strstr(buf, "another knob ["));
    EVS_CHECK(strstr(buf, "--quiet") && strstr(buf, "--help"));
    char *a[] = {"test", "--help"};
    const char **pos = NULL;
    int np = 0;
    EVS_CHECK(parse(2, a, &pos, &np) == EVS_OPTS_HELP_SHOWN);
    free(buf);
}

static void test_errors(void)
{
    evs_error_clear();
    EVS_CHECK(evs_error_message() == NULL);
    EVS_CHECK(evs_fail(EVS_ERR_FORMAT, "inner", "bad %d\nline", 3) == EVS_ERR_FORMAT);
    evs_error("outer", "ignored");
    EVS_CHECK(!strcmp(evs_error_message(), "inner: bad 3 line"));
    EVS_CHECK(strcmp(evs_strerror(EVS_ERR_CRC), "checksum mismatch") == 0);
    EVS_CHECK(strcmp(evs_strerror(EVS_ERROR(ENOENT)), strerror(ENOENT)) == 0);
    evs_error_clear();
}

/* evs_atomic_file: the handle's stream, its writes checked at commit. */
static void test_atomic_file(void)
{
    char dir[] = "/tmp/evs_core_XXXXXX";
    EVS_CHECK(mkdtemp(dir) != NULL);
    char final[512];
    snprintf(final, sizeof(final), "%s/out.txt", dir);
    EvsAtomic *a = NULL;
    FILE *f = NULL, *g = NULL;
    EVS_CHECK(evs_atomic_new(&a, final, "test") == 0);
    EVS_CHECK(evs_atomic_file(a, &f, "w") == 0 && f);
    EVS_CHECK(evs_atomic_file(a, &g, "w") == 0 && g == f); /* one stream per handle */
    fputs("hello\n", f);
    EVS_CHECK(access(final, F_OK) != 0);
    EVS_CHECK(evs_atomic_commit(&a) == 0 && a == NULL);
    char *data = NULL;
    size_t n = 0;
    EVS_CHECK(evs_file_load(&data, &n, final, "test") == 0 && n == 6 && !strcmp(data, "hello\n"));
    free(data);
    /* abort closes the stream and leaves nothing */
    EVS_CHECK(evs_atomic_new(&a, final, "test") == 0 && evs_atomic_file(a, &f, "w") == 0);
    char tmp[600];
    snprintf(tmp, sizeof(tmp), "%s", evs_atomic_path(a));
    fputs("x", f);
    evs_atomic_abort(&a);
    EVS_CHECK(a == NULL && access(tmp, F_OK) != 0);
    EVS_CHECK(evs_file_load(&data, &n, final, "test") == 0 && n == 6);
    free(data);
    /* a full disk shows at the flush: the commit fails with one message */
    if (access("/dev/full", W_OK) == 0) {
        evs_error_clear();
        EVS_CHECK(evs_atomic_new(&a, "/dev/full", "test") == 0 && evs_atomic_file(a, &f, "w") == 0);
        fputs("lost", f);
        EVS_CHECK(evs_atomic_commit(&a) == EVS_ERR_IO && a == NULL);
        EVS_CHECK(evs_error_message() && strstr(evs_error_message(), "write failed"));
        evs_error_clear();
    }
    unlink(final);
    rmdir(dir);
}

static void test_atomic(void)
{
    char dir[] = "/tmp/evs_core_XXXXXX";
    EVS_CHECK(mkdtemp(dir) != NULL);
    char final[512];
    snprintf(final, sizeof(final), "%s/out.txt", dir);
    EvsAtomic *a = NULL;
    EVS_CHECK(evs_atomic_new(&a, final, "test") == 0);
    FILE *f = fopen(evs_atomic_path(a), "w");
    fputs("hello", f);
    fclose(f);
    EVS_CHECK(access(final, F_OK) != 0); /* nothing under the final name yet */
    EVS_CHECK(evs_atomic_commit(&a) == 0 && a == NULL);
    char *data = NULL;
    size_t n = 0;
    EVS_CHECK(evs_file_load(&data, &n, final, "test") == 0 && n == 5 && !strcmp(data, "hello"));
    free(data);

    EVS_CHECK(evs_atomic_new(&a, final, "test") == 0);
    char tmp[600];
    snprintf(tmp, sizeof(tmp), "%s", evs_atomic_path(a));
    evs_atomic_abort(&a);
    EVS_CHECK(a == NULL && access(tmp, F_OK) != 0);

    evs_error_clear();
    EVS_CHECK(evs_atomic_new(&a, "/nonexistent-dir/x.mp4", "test") < 0 && a == NULL);
    EVS_CHECK(evs_error_message() && strstr(evs_error_message(), "/nonexistent-dir/x.mp4"));
    evs_error_clear();
    EVS_CHECK(evs_file_load(&data, &n, "/nonexistent-file", "test") == EVS_ERROR(ENOENT));
    unlink(final);

    /* Special files are written in place: a rename would replace the node
     * itself (as root, /dev/null would become a regular file). */
    struct stat st;
    EVS_CHECK(evs_atomic_new(&a, "/dev/null", "test") == 0);
    EVS_CHECK(a && !strcmp(evs_atomic_path(a), "/dev/null"));
    f = fopen(evs_atomic_path(a), "w");
    EVS_CHECK(f && fputs("x", f) >= 0);
    if (f)
        fclose(f);
    EVS_CHECK(evs_atomic_commit(&a) == 0 && a == NULL);
    EVS_CHECK(stat("/dev/null", &st) == 0 && S_ISCHR(st.st_mode));
    EVS_CHECK(evs_atomic_new(&a, "/dev/null", "test") == 0);
    evs_atomic_abort(&a);
    EVS_CHECK(a == NULL && stat("/dev/null", &st) == 0 && S_ISCHR(st.st_mode));

    char fifo[600];
    snprintf(fifo, sizeof(fifo), "%s/fifo", dir);
    EVS_CHECK(mkfifo(fifo, 0600) == 0);
    EVS_CHECK(evs_atomic_new(&a, fifo, "test") == 0 && !strcmp(evs_atomic_path(a), fifo));
    evs_atomic_abort(&a);
    EVS_CHECK(lstat(fifo, &st) == 0 && S_ISFIFO(st.st_mode));
    unlink(fifo);

    /* A symbolic link keeps pointing at its target, which gets the bytes. */
    char target[600], link[600];
    snprintf(target, sizeof(target), "%s/target.txt", dir);
    snprintf(link, sizeof(link), "%s/link.txt", dir);
    f = fopen(target, "w");
    EVS_CHECK(f != NULL);
    if (f)
        fclose(f);
    EVS_CHECK(symlink(target, link) == 0);
    EVS_CHECK(evs_atomic_new(&a, link, "test") == 0);
    f = fopen(evs_atomic_path(a), "w");
    fputs("via link", f);
    fclose(f);
    EVS_CHECK(evs_atomic_commit(&a) == 0);
    EVS_CHECK(lstat(link, &st) == 0 && S_ISLNK(st.st_mode));
    EVS_CHECK(evs_file_load(&data, &n, target, "test") == 0 && n == 8);
    free(data);
    unlink(link);
    snprintf(tmp, sizeof(tmp), "%s/nowhere", dir);
    EVS_CHECK(symlink(tmp, link) == 0);
    evs_error_clear();
    EVS_CHECK(evs_atomic_new(&a, link, "test") < 0 && a == NULL);
    EVS_CHECK(evs_error_message() && strstr(evs_error_message(), "link"));
    evs_error_clear();
    unlink(link);
    unlink(target);

    /* A name of NAME_MAX bytes still gets a temporary beside it. */
    char longname[600];
    int k = snprintf(longname, sizeof(longname), "%s/", dir);
    memset(longname + k, 'n', 255);
    longname[k + 255] = 0;
    EVS_CHECK(evs_atomic_new(&a, longname, "test") == 0);
    f = a ? fopen(evs_atomic_path(a), "w") : NULL;
    EVS_CHECK(f != NULL);
    if (f)
        fclose(f);
    EVS_CHECK(evs_atomic_commit(&a) == 0 && access(longname, F_OK) == 0);
    unlink(longname);
    rmdir(dir);
}

static void test_images(void)
{
    EvsImage *rgb = NULL, *g = NULL, *back = NULL;
    EVS_CHECK(evs_image_alloc(&rgb, 5, 3, EVS_PIX_RGB24) == 0);
    EVS_CHECK(rgb->stride % 32 == 0 && rgb->channels == 3);
    EVS_IMG_U8(rgb, 2, 1, 0) = 255;
    EVS_IMG_U8(rgb, 2, 1, 1) = 255;
    EVS_IMG_U8(rgb, 2, 1, 2) = 255;
    EVS_IMG_U8(rgb, 4, 2, 1) = 100;
    EVS_CHECK(evs_image_convert_new(&g, rgb, EVS_PIX_GRAYF) == 0);
    EVS_CHECK_NEAR(EVS_IMG_F(g, 2, 1, 0), 1.0, 1e-6);
    EVS_CHECK_NEAR(EVS_IMG_F(g, 4, 2, 0), 0.587 * 100 / 255.0, 1e-6);
    EVS_CHECK(evs_image_convert_new(&back, g, EVS_PIX_RGB24) == 0);
    EVS_CHECK(EVS_IMG_U8(back, 4, 2, 2) == 59); /* round(0.587*100) replicated to all channels */
    evs_image_free(&rgb);
    evs_image_free(&g);
    evs_image_free(&back);
    EVS_CHECK(rgb == NULL);
    evs_error_clear();
    EVS_CHECK(evs_image_alloc(&rgb, 0, 3, EVS_PIX_GRAY8) == EVS_ERR_INVAL && rgb == NULL);
}

static int painted(const EvsImage *im, const uint8_t rgb[3])
{
    int n = 0;
    for (int y = 0; y < im->height; y++)
        for (int x = 0; x < im->width; x++)
            n += EVS_IMG_U8(im, x, y, 0) == rgb[0] && EVS_IMG_U8(im, x, y, 1) == rgb[1] &&
                 EVS_IMG_U8(im, x, y, 2) == rgb[2];
    return n;
}

static int is(const EvsImage *im, int x, int y, const uint8_t rgb[3])
{
    return !memcmp(&EVS_IMG_U8(im, x, y, 0), rgb, 3);
}

/* Pixel counts are closed forms of the pen shapes, so a change of pen,
 * clipping or dash phase shows as a wrong count. */
static void test_draw(void)
{
    static const uint8_t red[3] = {220, 30, 30}, blue[3] = {30, 60, 220}, zero[3] = {0, 0, 0};
    EvsImage *im = NULL, *g = NULL;
    EVS_CHECK(evs_image_alloc(&im, 40, 30, EVS_PIX_RGB24) == 0);
    if (!im)
        return;

    evs_draw_pixel(im, 3, 4, red);
    evs_draw_pixel(im, -1, 4, red);
    evs_draw_pixel(im, 40, 4, red);
    evs_draw_pixel(im, 3, 30, red);
    EVS_CHECK(is(im, 3, 4, red) && painted(im, red) == 1);
    EVS_CHECK(evs_image_alloc(&g, 4, 4, EVS_PIX_GRAY8) == 0);
    if (g) {
        evs_draw_pixel(g, 1, 1, red); /* another format: left alone */
        EVS_CHECK(EVS_IMG_U8(g, 1, 1, 0) == 0);
    }
    evs_image_free(&g);

    memset(im->data, 0, im->stride * (size_t)im->height);
    evs_draw_line(im, 5, 10, 15, 10, red, 1); /* both ends included */
    EVS_CHECK(painted(im, red) == 11 && is(im, 5, 10, red) && is(im, 15, 10, red));
    evs_draw_line(im, 0, 0, 7, 7, blue, 2); /* square pen hangs right and down */
    EVS_CHECK(is(im, 0, 0, blue) && is(im, 8, 8, blue) && is(im, 1, 0, blue) &&
              !is(im, 2, 0, blue) && painted(im, blue) == 9 + 2 * 8);

    memset(im->data, 0, im->stride * (size_t)im->height);
    evs_draw_line_round(im, 10, 10, 20, 10, red, 1, 0); /* 3 rows, one more pixel each end */
    EVS_CHECK(painted(im, red) == 3 * 11 + 2 && is(im, 9, 10, red) && is(im, 21, 10, red) &&
              !is(im, 9, 9, red) && is(im, 10, 9, red));
    memset(im->data, 0, im->stride * (size_t)im->height);
    evs_draw_line_round(im, 2, 5, 30, 5, red, 0, 3); /* on 2-4, 8-10, ..., 26-28 */
    EVS_CHECK(painted(im, red) == 5 * 3 && is(im, 2, 5, red) && is(im, 4, 5, red) &&
              !is(im, 5, 5, red) && !is(im, 7, 5, red) && is(im, 8, 5, red) && is(im, 28, 5, red) &&
              !is(im, 29, 5, red) && !is(im, 30, 5, red));

    memset(im->data, 0, im->stride * (size_t)im->height);
    evs_draw_disc(im, 20.4, 15.4, 4, blue); /* 49 lattice points within radius 4 */
    EVS_CHECK(painted(im, blue) == 49 && is(im, 20, 11, blue) && is(im, 24, 15, blue) &&
              !is(im, 24, 16, blue) && !is(im, 23, 18, blue) && is(im, 22, 18, blue));
    evs_draw_disc(im, 0, 0, 4, red); /* a quarter inside the image */
    EVS_CHECK(painted(im, red) == 17);
    evs_draw_disc(im, 3, 3, 0, red);
    EVS_CHECK(painted(im, red) == 18);

    /* Garbage coordinates and sizes must return, not hang or write outside. */
    memset(im->data, 0, im->stride * (size_t)im->height);
    evs_draw_line(im, NAN, 0, 1e30, -1e30, red, 1000000);
    evs_draw_line_round(im, -1e30, NAN, 5, 5, red, 1000000, -3);
    evs_draw_disc(im, NAN, INFINITY, 1000000, red);
    EVS_CHECK(painted(im, zero) + painted(im, red) == 40 * 30);
    evs_image_free(&im);
}

/* The cache bound: least recently used matching files go first, others
 * never; a touched file counts as just used. */
static void test_cache_prune(void)
{
    char dir[] = "/tmp/evs-test-cache-XXXXXX";
    EVS_CHECK(mkdtemp(dir) != NULL);
    const char *names[] = {"geo-a.bin", "gtab-b.bin", "geo-c.bin", "other.bin", "gtab-d.bin"};
    const time_t when[] = {1000, 2000, 3000, 100, 4000};
    char path[512];
    for (int i = 0; i < 5; i++) {
        snprintf(path, sizeof(path), "%s/%s", dir, names[i]);
        FILE *f = fopen(path, "wb");
        for (int k = 0; f && k < 1000; k++)
            fputc(k, f);
        if (f)
            fclose(f);
        struct timespec ts[2] = {{when[i], 0}, {when[i], 0}};
        EVS_CHECK(utimensat(AT_FDCWD, path, ts, 0) == 0);
    }
    snprintf(path, sizeof(path), "%s/geo-a.bin", dir);
    evs_cache_touch(path); /* now the newest */
    const char *const mine[] = {"geo-", "gtab-", NULL};
    EVS_CHECK(evs_cache_prune(dir, mine, 4000) == 0); /* 4 x 1000 bytes: fits */
    EVS_CHECK(evs_cache_prune(dir, mine, 2500) == 2); /* gtab-b, then geo-c */
    int left[5];
    for (int i = 0; i < 5; i++) {
        snprintf(path, sizeof(path), "%s/%s", dir, names[i]);
        left[i] = access(path, F_OK) == 0;
    }
    EVS_CHECK(left[0] && !left[1] && !left[2] && left[3] && left[4]);
    EVS_CHECK(evs_cache_prune("/nonexistent/evs", mine, 0) == 0);
    for (int i = 0; i < 5; i++) {
        snprintf(path, sizeof(path), "%s/%s", dir, names[i]);
        unlink(path);
    }
    rmdir(dir);
}

static void *save_in_thread(void *arg)
{
    evs_error_clear();
    evs_fail(EVS_ERR_FORMAT, "worker", "bad frame %d", 7);
    evs_error_save(arg);
    return NULL;
}

static void test_helpers(void)
{
    char b[64];
    evs_path_base(b, sizeof(b), "dir.x/sub/bbaf2n.align");
    EVS_CHECK(!strcmp(b, "bbaf2n"));
    evs_path_base(b, sizeof(b), "a.b.c");
    EVS_CHECK(!strcmp(b, "a.b"));
    evs_path_base(b, sizeof(b), ".hidden");
    EVS_CHECK(!strcmp(b, ".hidden"));
    evs_path_base(b, 4, "longname.txt");
    EVS_CHECK(!strcmp(b, "lon"));

    /* One tie rule: the first match in byte order, regular files only. */
    char dir[] = "/tmp/evs_find_XXXXXX", p[600], out[700];
    EVS_CHECK(mkdtemp(dir) != NULL);
    const char *names[] = {"clip.wav", "clip.mp4", "clip2.mp4", "clip.x.y", ".clip.z"};
    for (int i = 0; i < 5; i++) {
        snprintf(p, sizeof(p), "%s/%s", dir, names[i]);
        FILE *f = fopen(p, "w");
        EVS_CHECK(f != NULL);
        if (f)
            fclose(f);
    }
    snprintf(p, sizeof(p), "%s/clip.aaa", dir);
    EVS_CHECK(mkdir(p, 0700) == 0);
    EVS_CHECK(evs_dir_find_base(out, sizeof(out), dir, "clip") == 1);
    snprintf(p, sizeof(p), "%s/clip.mp4", dir);
    EVS_CHECK(!strcmp(out, p));
    EVS_CHECK(evs_dir_find_base(out, sizeof(out), dir, "clip.x") == 1);
    EVS_CHECK(evs_dir_find_base(out, sizeof(out), dir, "none") == 0 && out[0] == 0);
    evs_error_clear();
    EVS_CHECK(evs_dir_find_base(out, sizeof(out), "/nonexistent-dir", "x") < 0);
    EVS_CHECK(evs_error_message() && strstr(evs_error_message(), "/nonexistent-dir"));
    evs_error_clear();
    for (int i = 0; i < 5; i++) {
        snprintf(p, sizeof(p), "%s/%s", dir, names[i]);
        unlink(p);
    }
    snprintf(p, sizeof(p), "%s/clip.aaa", dir);
    rmdir(p);
    rmdir(dir);

    /* Lines: LF and CRLF, a last line without a terminator, numbering. */
    char text[] = "one\r\ntwo\n\nlast";
    char *cur = text, *l;
    int line = 0, n = 0;
    const char *want[] = {"one", "two", "", "last"};
    while ((l = evs_line_next(&cur, &line))) {
        EVS_CHECK(n < 4 && !strcmp(l, want[n]));
        n++;
    }
    EVS_CHECK(n == 4 && line == 4);

    /* Growable arrays keep their contents and refuse absurd sizes. */
    int *v = NULL, cap = 0;
    for (int i = 0; i < 1000; i++) {
        EVS_CHECK(EVS_ARRAY_GROW(v, cap, i + 1) == 0);
        v[i] = i;
    }
    EVS_CHECK(cap >= 1000 && v[999] == 999 && v[0] == 0);
    int ok = 1;
    for (int i = 0; i < 1000; i++)
        ok &= v[i] == i;
    EVS_CHECK(ok);
    EVS_CHECK(EVS_ARRAY_GROW(v, cap, -1) == 0); /* nothing needed */
    double *big = NULL;
    int bcap = 0;
    evs_error_clear();
    EVS_CHECK(evs__array_grow(&big, &bcap, 1 << 30, SIZE_MAX / 8) < 0 && big == NULL && bcap == 0);
    evs_error_clear();
    free(v);

    /* An error recorded in a worker thread reaches this one verbatim. */
    EvsErrorSaved saved;
    pthread_t th;
    EVS_CHECK(pthread_create(&th, NULL, save_in_thread, &saved) == 0);
    pthread_join(th, NULL);
    evs_error_clear();
    evs_fail(EVS_ERR_INVAL, "main", "a later message");
    EVS_CHECK(evs_error_restore(&saved, EVS_ERR_FORMAT) == EVS_ERR_FORMAT);
    EVS_CHECK(!strcmp(evs_error_message(), "worker: bad frame 7"));
    EvsErrorSaved none;
    evs_error_clear();
    evs_error_save(&none);
    EVS_CHECK(!none.set);
    EVS_CHECK(evs_error_restore(&none, EVS_ERR_CRC) == EVS_ERR_CRC);
    EVS_CHECK(evs_error_message() && strstr(evs_error_message(), "checksum mismatch"));
    evs_error_clear();
}

/* Inputs with no size: a device that never ends, a FIFO with no writer
 * (which blocked the open), a directory. Each is refused at once; SIGALRM
 * ends the test if one is read without end. */
static void test_read_special(void)
{
    char *data = NULL;
    size_t n = 0;
    alarm(20);
    EVS_CHECK(evs_file_load(&data, &n, "/dev/zero", "test") == EVS_ERR_INVAL && !data);
    EVS_CHECK(strstr(evs_error_message(), "not a regular file"));
    evs_error_clear();
    char fifo[] = "/tmp/evs_test_fifo_XXXXXX";
    int fd = mkstemp(fifo);
    close(fd);
    unlink(fifo);
    EVS_CHECK(mkfifo(fifo, 0600) == 0);
    EVS_CHECK(evs_file_load(&data, &n, fifo, "test") == EVS_ERR_INVAL && !data);
    unlink(fifo);
    evs_error_clear();
    EVS_CHECK(evs_file_load(&data, &n, "/tmp", "test") == EVS_ERR_INVAL && !data);
    EVS_CHECK(strstr(evs_error_message(), "is a directory"));
    evs_error_clear();
    alarm(0);
}

int main(void)
{
    test_read_special();
    test_cache_prune();
    test_options();
    test_options_given();
    test_options_help();
    test_errors();
    test_atomic();
    test_atomic_file();
    test_helpers();
    test_images();
    test_draw();
    return EVS_CHECK_DONE();
}
