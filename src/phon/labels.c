/* Time-labelled symbol lists: the object, validation, text normalisation
 * (BOM, UTF-16, CRLF, UTF-8 check), format detection and the load/save
 * dispatch. The list ties video frames to visemes (paper Sec. II-D, III-B). */
#include "labels_priv.h"

#include <ctype.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

/* ---------------------------------------------------------------- object */

int evs_labels_new(EvsLabels **out)
{
    *out = calloc(1, sizeof(**out));
    if (!*out)
        return evs_fail(EVS_ERR_NOMEM, "labels", "out of memory");
    return 0;
}

int evs_labels_add(EvsLabels *self, double start, double end, const char *sym, int line)
{
    int rc = EVS_ARRAY_GROW(self->v, self->cap, self->n + 1);
    if (rc < 0)
        return rc;
    char *s = strdup(sym ? sym : "");
    if (!s)
        return evs_fail(EVS_ERR_NOMEM, "labels", "out of memory");
    self->v[self->n++] = (EvsLabel){start, end, s, line};
    return 0;
}

void evs_labels_free(EvsLabels **self)
{
    if (!self || !*self)
        return;
    for (int i = 0; i < (*self)->n; i++)
        free((*self)->v[i].sym);
    free((*self)->v);
    free(*self);
    *self = NULL;
}

int evs__lab_fail(const EvsLabels *self, int line, int code, const char *fmt, ...)
{
    char msg[768];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof(msg), fmt, ap);
    va_end(ap);
    const char *src = self && self->source[0] ? self->source : "<labels>";
    if (line > 0)
        return evs_fail(code, "labels", "%s:%d: %s", src, line, msg);
    return evs_fail(code, "labels", "%s: %s", src, msg);
}

int evs_labels_validate(const EvsLabels *self)
{
    /* Exact decimal copies of a shared boundary parse to the same double;
     * the tolerance only forgives rounding in tools that add durations. */
    const double eps = 1e-9;
    for (int i = 0; i < self->n; i++) {
        const EvsLabel *l = &self->v[i];
        if (!isfinite(l->start) || !isfinite(l->end))
            return evs__lab_fail(self, l->line, EVS_ERR_FORMAT, "time is not a finite number");
        if (l->start < -eps)
            return evs__lab_fail(self, l->line, EVS_ERR_FORMAT, "negative time %.6f", l->start);
        if (l->end - l->start <= 0) {
            if (l->end == l->start)
                return evs__lab_fail(self, l->line, EVS_ERR_FORMAT,
                                     "zero duration for '%s' at %.6f s", l->sym, l->start);
            return evs__lab_fail(self, l->line, EVS_ERR_FORMAT,
                                 "negative duration for '%s' (start %.6f > end %.6f)", l->sym,
                                 l->start, l->end);
        }
        if (i > 0) {
            const EvsLabel *p = &self->v[i - 1];
            if (l->start < p->start - eps)
                return evs__lab_fail(self, l->line, EVS_ERR_FORMAT,
                                     "unsorted: '%s' starts at %.6f, before the previous label "
                                     "'%s' (line %d) at %.6f",
                                     l->sym, l->start, p->sym, p->line, p->start);
            if (l->start < p->end - eps)
                return evs__lab_fail(self, l->line, EVS_ERR_FORMAT,
                                     "overlap: '%s' starts at %.6f, before the previous label "
                                     "'%s' (line %d) ends at %.6f",
                                     l->sym, l->start, p->sym, p->line, p->end);
        }
    }
    return 0;
}

/* ------------------------------------------------------------ text tools */

int evs__lab_number(double *out, const char *tok)
{
    if (!tok || !*tok)
        return 0;
    /* strtod also takes "nan", "inf" and hex floats; label files never do. */
    const char *c = tok;
    if (*c == '+' || *c == '-')
        c++;
    if (!isdigit((unsigned char)*c) && !(*c == '.' && isdigit((unsigned char)c[1])))
        return 0;
    if (c[0] == '0' && (c[1] == 'x' || c[1] == 'X'))
        return 0;
    char *end;
    errno = 0;
    double v = strtod(tok, &end);
    if (*end || errno == ERANGE || !isfinite(v))
        return 0;
    *out = v;
    return 1;
}

int evs__lab_is_integer(const char *tok)
{
    if (*tok == '+' || *tok == '-')
        tok++;
    if (!*tok)
        return 0;
    for (; *tok; tok++)
        if (!isdigit((unsigned char)*tok))
            return 0;
    return 1;
}

char *evs__lab_trim(char *s)
{
    while (*s == ' ' || *s == '\t')
        s++;
    size_t n = strlen(s);
    while (n && (s[n - 1] == ' ' || s[n - 1] == '\t'))
        s[--n] = 0;
    return s;
}

char *evs__lab_token(char **s)
{
    char *p = *s;
    while (*p == ' ' || *p == '\t')
        p++;
    if (!*p) {
        *s = p;
        return NULL;
    }
    char *t = p;
    while (*p && *p != ' ' && *p != '\t')
        p++;
    if (*p)
        *p++ = 0;
    *s = p;
    return t;
}

static const char *const arpabet[] = {"AA", "AE", "AH", "AO", "AW", "AX", "AXR", "AY", "B",  "CH",
                                      "D",  "DH", "DX", "EH", "EL", "EM", "EN",  "ER", "EY", "F",
                                      "G",  "HH", "IH", "IX", "IY", "JH", "K",   "L",  "M",  "N",
                                      "NG", "NX", "OW", "OY", "P",  "R",  "S",   "SH", "T",  "TH",
                                      "UH", "UW", "V",  "W",  "WH", "Y",  "Z",   "ZH", NULL};

static int is_silence(const char *s)
{
    return !*s || !strcasecmp(s, "sil") || !strcasecmp(s, "sp") || !strcasecmp(s, "spn") ||
           !strcmp(s, "_") || !strcasecmp(s, "pau");
}

static int is_arpabet(const char *s)
{
    char b[8];
    size_t n = strlen(s);
    if (n == 0 || n >= sizeof(b))
        return 0;
    memcpy(b, s, n + 1);
    if (n > 1 && b[n - 1] >= '0' && b[n - 1] <= '2')
        b[--n] = 0;
    for (int i = 0; arpabet[i]; i++)
        if (!strcmp(b, arpabet[i]))
            return 1;
    return 0;
}

void evs__lab_guess_level(EvsLabels *self)
{
    /* Phone symbols are at most two letters in SAMPA and ARPAbet (AXR
     * aside); three or more lowercase letters is a word ("bin", "blue"). */
    int words = 0, speech = 0;
    for (int i = 0; i < self->n; i++) {
        const char *s = self->v[i].sym;
        if (is_silence(s))
            continue;
        speech++;
        size_t n = strlen(s), lower = 0;
        for (const char *c = s; *c; c++)
            lower += *c >= 'a' && *c <= 'z';
        if (n >= 3 && lower == n && !is_arpabet(s))
            words++;
    }
    if (speech && 2 * words >= speech)
        self->level = EVS_LEVEL_WORD;
}

void evs__lab_guess_phoneset(EvsLabels *self)
{
    if (self->phoneset[0])
        return;
    if (self->level == EVS_LEVEL_WORD) {
        snprintf(self->phoneset, sizeof(self->phoneset), "words");
        return;
    }
    /* Lowercase ARPAbet (TIMIT style) counts when a two-letter phone shows
     * it is not Spanish SAMPA, whose single letters also fold into ARPAbet. */
    int arpa = 1, arpa_fold = 1, two = 0, speech = 0, nonascii = 0;
    for (int i = 0; i < self->n; i++) {
        const char *s = self->v[i].sym;
        char up[8];
        size_t n = strlen(s);
        for (const char *c = s; *c; c++)
            if ((unsigned char)*c >= 0x80)
                nonascii = 1;
        if (is_silence(s))
            continue;
        speech = 1;
        if (!is_arpabet(s))
            arpa = 0;
        if (n < sizeof(up)) {
            for (size_t k = 0; k <= n; k++)
                up[k] = (char)toupper((unsigned char)s[k]);
            if (!is_arpabet(up))
                arpa_fold = 0;
            if (n >= 2 && isalpha((unsigned char)s[1]))
                two = 1;
        } else {
            arpa_fold = 0;
        }
    }
    const char *ps = speech && (arpa || (arpa_fold && two)) ? "arpabet"
                     : nonascii                             ? "ipa"
                                                            : "sampa";
    snprintf(self->phoneset, sizeof(self->phoneset), "%s", ps);
}

/* --------------------------------------------------------- normalisation */

static int put_utf8(char *o, unsigned cp)
{
    if (cp < 0x80) {
        o[0] = (char)cp;
        return 1;
    }
    if (cp < 0x800) {
        o[0] = (char)(0xC0 | (cp >> 6));
        o[1] = (char)(0x80 | (cp & 0x3F));
        return 2;
    }
    if (cp < 0x10000) {
        o[0] = (char)(0xE0 | (cp >> 12));
        o[1] = (char)(0x80 | ((cp >> 6) & 0x3F));
        o[2] = (char)(0x80 | (cp & 0x3F));
        return 3;
    }
    o[0] = (char)(0xF0 | (cp >> 18));
    o[1] = (char)(0x80 | ((cp >> 12) & 0x3F));
    o[2] = (char)(0x80 | ((cp >> 6) & 0x3F));
    o[3] = (char)(0x80 | (cp & 0x3F));
    return 4;
}

/* Praat writes non-ASCII TextGrids as UTF-16 with a BOM. */
static int utf16_to_utf8(const EvsLabels *self, const unsigned char *d, size_t n, int be,
                         char **out, size_t *outlen)
{
    if (n % 2)
        return evs__lab_fail(self, 0, EVS_ERR_FORMAT, "truncated UTF-16 text (odd byte count)");
    char *o = malloc(n / 2 * 3 + 4), *w = o;
    if (!o)
        return evs_fail(EVS_ERR_NOMEM, "labels", "out of memory");
    int line = 1;
    for (size_t i = 0; i + 1 < n; i += 2) {
        unsigned u = be ? (unsigned)(d[i] << 8 | d[i + 1]) : (unsigned)(d[i + 1] << 8 | d[i]);
        if (u >= 0xD800 && u < 0xDC00) {
            unsigned lo = 0;
            if (i + 3 < n)
                lo = be ? (unsigned)(d[i + 2] << 8 | d[i + 3])
                        : (unsigned)(d[i + 3] << 8 | d[i + 2]);
            if (lo < 0xDC00 || lo >= 0xE000) {
                free(o);
                return evs__lab_fail(self, line, EVS_ERR_FORMAT, "invalid UTF-16 surrogate pair");
            }
            u = 0x10000 + ((u - 0xD800) << 10) + (lo - 0xDC00);
            i += 2;
        } else if (u >= 0xDC00 && u < 0xE000) {
            free(o);
            return evs__lab_fail(self, line, EVS_ERR_FORMAT, "invalid UTF-16 surrogate pair");
        } else if (u == 0) {
            free(o);
            return evs__lab_fail(self, line, EVS_ERR_FORMAT, "NUL character in text");
        }
        if (u == '\n')
            line++;
        w += put_utf8(w, u);
    }
    *w = 0;
    *out = o;
    *outlen = (size_t)(w - o);
    return 0;
}

/* Length of a valid UTF-8 sequence at s (bounded by e), 0 when invalid. */
static int utf8_len(const unsigned char *s, const unsigned char *e)
{
    unsigned c = s[0];
    int n;
    unsigned cp, min;
    if (c < 0x80)
        return 1;
    if ((c & 0xE0) == 0xC0)
        n = 2, cp = c & 0x1F, min = 0x80;
    else if ((c & 0xF0) == 0xE0)
        n = 3, cp = c & 0x0F, min = 0x800;
    else if ((c & 0xF8) == 0xF0)
        n = 4, cp = c & 0x07, min = 0x10000;
    else
        return 0;
    if (e - s < n)
        return 0;
    for (int k = 1; k < n; k++) {
        if ((s[k] & 0xC0) != 0x80)
            return 0;
        cp = cp << 6 | (s[k] & 0x3F);
    }
    if (cp < min || cp > 0x10FFFF || (cp >= 0xD800 && cp < 0xE000))
        return 0;
    return n;
}

int evs_transcript_check(const char *text, size_t len, const char *source)
{
    const unsigned char *p = (const unsigned char *)text, *e = p + len;
    int letters = 0;
    if (len >= 3 && p[0] == 0xEF && p[1] == 0xBB && p[2] == 0xBF)
        p += 3;
    while (p < e) {
        int n = *p ? utf8_len(p, e) : 0;
        if (!n)
            return evs_fail(EVS_ERR_FORMAT, "align",
                            "%s: not UTF-8 text (byte 0x%02X at %zu); a transcript is plain text",
                            source, *p, (size_t)(p - (const unsigned char *)text));
        if (n == 1 && ((*p < 0x20 && !isspace(*p)) || *p == 0x7F))
            return evs_fail(EVS_ERR_FORMAT, "align",
                            "%s: control character 0x%02X at byte %zu; a transcript is plain text",
                            source, *p, (size_t)(p - (const unsigned char *)text));
        letters += n > 1 || isalpha(*p);
        p += n;
    }
    if (!letters)
        return evs_fail(EVS_ERR_FORMAT, "align", "%s: the transcript holds no words", source);
    return 0;
}

/* Turn raw bytes into NUL-terminated UTF-8 with '\n' line ends. A UTF-8
 * BOM and CRLF are accepted silently (Windows editors write them). */
static int normalize(const EvsLabels *self, const char *data, size_t size, char **out,
                     size_t *outlen)
{
    const unsigned char *d = (const unsigned char *)data;
    char *u16 = NULL;
    size_t u16len = 0;
    int rc = 0;
    *out = NULL;
    if (size >= 2 && ((d[0] == 0xFF && d[1] == 0xFE) || (d[0] == 0xFE && d[1] == 0xFF))) {
        if ((rc = utf16_to_utf8(self, d + 2, size - 2, d[0] == 0xFE, &u16, &u16len)) < 0)
            return rc;
        d = (const unsigned char *)u16;
        size = u16len;
    } else if (size >= 3 && d[0] == 0xEF && d[1] == 0xBB && d[2] == 0xBF) {
        d += 3;
        size -= 3;
    }
    char *o = malloc(size + 1), *w = o;
    if (!o) {
        free(u16);
        return evs_fail(EVS_ERR_NOMEM, "labels", "out of memory");
    }
    int line = 1, blank = 1;
    const unsigned char *e = d + size;
    for (const unsigned char *p = d; p < e;) {
        if (*p == 0) {
            rc = evs__lab_fail(self, line, EVS_ERR_FORMAT,
                               "NUL byte: binary data or UTF-16 without a byte-order mark");
            goto end;
        }
        if (*p == '\r') {
            *w++ = '\n';
            line++;
            p += (p + 1 < e && p[1] == '\n') ? 2 : 1;
            continue;
        }
        int n = utf8_len(p, e);
        if (!n) {
            rc = evs__lab_fail(self, line, EVS_ERR_FORMAT,
                               "not UTF-8 text (byte 0x%02X); convert the file to UTF-8", *p);
            goto end;
        }
        if (*p == '\n')
            line++;
        else if (!isspace(*p))
            blank = 0;
        memcpy(w, p, (size_t)n);
        w += n;
        p += n;
    }
    *w = 0;
    if (blank) {
        rc = evs__lab_fail(self, 1, EVS_ERR_FORMAT, "empty file");
        goto end;
    }
    *out = o;
    *outlen = (size_t)(w - o);
    o = NULL;
end:
    free(o);
    free(u16);
    return rc;
}

/* ------------------------------------------------------------- detection */

typedef struct FormatEntry {
    const char *name;
    EvsLabReader read;
} FormatEntry;

static const FormatEntry formats[] = {
    {"tsv", evs__read_tsv},
    {"audacity", evs__read_audacity},
    {"grid", evs__read_grid},
    {"htk", evs__read_htk},
    {"mlf", evs__read_mlf},
    {"textgrid", evs__read_textgrid},
    {"pho", evs__read_pho},
    {"rhubarb-tsv", evs__read_rhubarb_tsv},
    {"rhubarb-json", evs__read_rhubarb_json},
    {"rhubarb-xml", evs__read_rhubarb_xml},
    {"moho", evs__read_moho},
    {"polly", evs__read_polly},
    {"mfa", evs__read_mfa},
    {NULL, NULL},
};

static const char *extension(const char *name)
{
    const char *slash = name ? strrchr(name, '/') : NULL;
    const char *dot = name ? strrchr(slash ? slash : name, '.') : NULL;
    return dot ? dot + 1 : "";
}

static const char *from_extension(const char *ext)
{
    static const char *const map[][2] = {
        {"tsv", "tsv"},         {"align", "grid"},        {"lab", "htk"},     {"rec", "htk"},
        {"mlf", "mlf"},         {"textgrid", "textgrid"}, {"pho", "pho"},     {"dat", "moho"},
        {"xml", "rhubarb-xml"}, {"marks", "polly"},       {"jsonl", "polly"}, {"txt", "audacity"},
    };
    for (size_t i = 0; i < sizeof(map) / sizeof(map[0]); i++)
        if (!strcasecmp(ext, map[i][0]))
            return map[i][1];
    return NULL;
}

/* Shape of the line-based formats from their first data lines. Content
 * decides the family; the extension and magnitudes decide within it. */
static const char *detect_lines(const char *text, const char *ext)
{
    int n_nns = 0, n_ns = 0, n_sn = 0, all_int = 1, backslash = 0, lines = 0;
    double maxv = 0;
    char *copy = strdup(text), *line, *cursor = copy;
    if (!copy)
        return NULL; /* the extension decides */
    while (lines < 50 && (line = evs_line_next(&cursor, NULL))) {
        /* The first 255 bytes of a line are enough to tell its shape. */
        if (strlen(line) > 255)
            line[255] = 0;
        char *s = evs__lab_trim(line);
        if (!*s || *s == '#' || *s == ';')
            continue;
        if (*s == '\\') {
            backslash = 1;
            continue;
        }
        lines++;
        char *cur = s, *t1 = evs__lab_token(&cur), *t2 = evs__lab_token(&cur),
             *t3 = evs__lab_token(&cur);
        double a, b;
        int na = evs__lab_number(&a, t1), nb = t2 && evs__lab_number(&b, t2);
        if (na && nb && t3) {
            n_nns++;
            if (!evs__lab_is_integer(t1) || !evs__lab_is_integer(t2))
                all_int = 0;
            if (b > maxv)
                maxv = b;
        } else if (na && t2 && !t3) {
            n_ns++;
            if (!evs__lab_is_integer(t1))
                all_int = 0;
        } else if (!na && nb) {
            n_sn++;
        }
    }
    free(copy);
    if (n_sn > n_nns && n_sn > n_ns)
        return "pho";
    if (n_ns > n_nns)
        return all_int ? "htk" : "rhubarb-tsv";
    if (!n_nns)
        return NULL;
    if (all_int) {
        if (!strcasecmp(ext, "align"))
            return "grid";
        if (!strcasecmp(ext, "lab") || !strcasecmp(ext, "rec"))
            return "htk";
        /* 2.5e6 is 0.25 s in HTK units but 100 s in GRID units; below 1000
         * the numbers are too small for either and are read as seconds. */
        if (maxv > 2.5e6)
            return "htk";
        if (maxv > 1000)
            return "grid";
        return "tsv";
    }
    if (backslash || !strcasecmp(ext, "txt"))
        return "audacity";
    return "tsv";
}

static const char *detect(const char *text, const char *name)
{
    const char *ext = extension(name);
    const char *p = text;
    while (isspace((unsigned char)*p))
        p++;
    if (!strncmp(p, "#!MLF!#", 7))
        return "mlf";
    if (!strncmp(p, "File type", 9) && strstr(p, "ooTextFile"))
        return "textgrid";
    if (!strncmp(p, "MohoSwitch1", 11))
        return "moho";
    if (*p == '<')
        return "rhubarb-xml";
    if (*p == '{' || *p == '[') {
        if (strstr(p, "\"mouthCues\""))
            return "rhubarb-json";
        if (strstr(p, "\"tiers\""))
            return "mfa";
        if (strstr(p, "\"type\"") && strstr(p, "\"time\""))
            return "polly";
        const char *f = from_extension(ext);
        return f ? f : "rhubarb-json";
    }
    const char *f = detect_lines(text, ext);
    if (f)
        return f;
    return from_extension(ext);
}

/* ------------------------------------------------------------ load, save */

int evs_labels_load_buffer(EvsLabels **out, const char *data, size_t size, const char *name,
                           const EvsLabelReadOpts *opts)
{
    EvsLabels *self = NULL;
    char *text = NULL;
    size_t len = 0;
    int rc;
    static const EvsLabelReadOpts defaults = {0};
    if (!opts)
        opts = &defaults;
    *out = NULL;
    if ((rc = evs_labels_new(&self)) < 0)
        return rc;
    snprintf(self->source, sizeof(self->source), "%s", name ? name : "<memory>");
    if ((rc = normalize(self, data, size, &text, &len)) < 0)
        goto end;
    const char *fmt = opts->format && *opts->format ? opts->format : detect(text, name);
    if (!fmt) {
        rc = evs__lab_fail(self, 1, EVS_ERR_FORMAT,
                           "unrecognised label format (use --from; see docs/LABELS.md)");
        goto end;
    }
    const FormatEntry *f = formats;
    while (f->name && strcasecmp(f->name, fmt))
        f++;
    if (!f->name) {
        rc = evs_fail(EVS_ERR_UNSUPPORTED, "labels", "unknown label format '%s'", fmt);
        goto end;
    }
    snprintf(self->format, sizeof(self->format), "%s", f->name);
    if ((rc = f->read(self, text, len, opts)) < 0)
        goto end;
    if (self->n == 0) {
        rc = evs__lab_fail(self, 1, EVS_ERR_FORMAT, "no labels in the file");
        goto end;
    }
    for (int i = 0; i < self->n; i++)
        if (self->v[i].end > EVS_LABELS_MAX_SECONDS) {
            rc = evs__lab_fail(self, self->v[i].line, EVS_ERR_FORMAT,
                               "time %.0f s is beyond 10 hours: the times look like another "
                               "unit (HTK 100 ns? GRID 1/25000 s? ms?); use --from",
                               self->v[i].end);
            goto end;
        }
    if ((rc = evs_labels_validate(self)) < 0)
        goto end;
    evs__lab_guess_phoneset(self);
    *out = self;
    self = NULL;
end:
    free(text);
    evs_labels_free(&self);
    return rc;
}

int evs_labels_load(EvsLabels **out, const char *path, const EvsLabelReadOpts *opts)
{
    char *data = NULL;
    size_t size = 0;
    *out = NULL;
    int rc = evs_file_load(&data, &size, path, "labels");
    if (rc < 0)
        return rc;
    rc = evs_labels_load_buffer(out, data, size, path, opts);
    free(data);
    return rc;
}

const char *evs_labels_format_for_path(const char *path)
{
    const char *ext = extension(path);
    if (!strcasecmp(ext, "textgrid"))
        return "textgrid";
    if (!strcasecmp(ext, "json"))
        return "rhubarb-json";
    if (!strcasecmp(ext, "tsv") || !strcasecmp(ext, "txt") || !strcasecmp(ext, "lab"))
        return "tsv";
    return NULL;
}

int evs_labels_save(const char *path, const EvsLabels *labels, const char *format)
{
    EvsAtomic *at = NULL;
    FILE *fp = NULL;
    int rc;
    if (!format)
        format = evs_labels_format_for_path(path);
    if (!format)
        format = "tsv";
    int (*write)(FILE *, const EvsLabels *) = NULL;
    if (!strcasecmp(format, "tsv"))
        write = evs__write_tsv;
    else if (!strcasecmp(format, "textgrid"))
        write = evs__write_textgrid;
    else if (!strcasecmp(format, "rhubarb-json") || !strcasecmp(format, "json"))
        write = evs__write_rhubarb_json;
    else
        return evs_fail(EVS_ERR_UNSUPPORTED, "labels",
                        "cannot write format '%s' (tsv, textgrid, rhubarb-json)", format);
    for (int i = 0; i < labels->n; i++)
        for (const char *c = labels->v[i].sym; *c; c++)
            if (*c == '\n' || *c == '\r' || *c == '\t')
                return evs_fail(EVS_ERR_FORMAT, "labels",
                                "%s: label %d: symbol contains a tab or line break", path, i + 1);
    EvsLabels *cues = NULL;
    /* Rhubarb's JSON holds mouth shapes: phones are converted. */
    if (write == evs__write_rhubarb_json && strcasecmp(labels->phoneset, "rhubarb")) {
        if ((rc = evs_cues_from_phones_new(&cues, labels, 1)) < 0)
            return rc;
        labels = cues;
    }
    if ((rc = evs_atomic_new(&at, path, "labels")) < 0)
        goto end;
    if ((rc = evs_atomic_file(at, &fp, "w")) < 0 || (rc = write(fp, labels)) < 0)
        goto end;
    rc = evs_atomic_commit(&at);
end:
    evs_atomic_abort(&at);
    evs_labels_free(&cues);
    return rc;
}

/* ------------------------------------------------------ shared helpers */

int evs__text_line(const char *text, size_t offset)
{
    int line = 1;
    for (size_t i = 0; i < offset && text[i]; i++)
        line += text[i] == '\n';
    return line;
}

size_t evs__json_find_key(const char *text, size_t from, const char *key)
{
    char pat[80];
    if (snprintf(pat, sizeof(pat), "\"%s\"", key) >= (int)sizeof(pat))
        return 0;
    const char *p = strstr(text + from, pat);
    return p ? (size_t)(p - text) + strlen(pat) : 0;
}

int *evs__json_elem_lines(const char *text, size_t from, const char *key, size_t n)
{
    int *lines = calloc(n ? n : 1, sizeof(*lines));
    size_t at = evs__json_find_key(text, from, key);
    if (!lines || !at)
        return lines;
    const char *p = text + at;
    int line = evs__text_line(text, at);
    while (*p && *p != '[') {
        line += *p == '\n';
        p++;
    }
    if (!*p)
        return lines;
    p++;
    /* One pass over the array: depth 0 commas separate the elements. */
    size_t k = 0;
    int depth = 0, started = 0;
    for (; *p && k < n; p++) {
        if (*p == '\n') {
            line++;
            continue;
        }
        if (*p == ' ' || *p == '\t' || *p == '\r')
            continue;
        if (depth == 0 && *p == ',') {
            k++;
            started = 0;
            continue;
        }
        if (depth == 0 && *p == ']')
            break;
        if (depth == 0 && !started) {
            lines[k] = line;
            started = 1;
        }
        if (*p == '"') { /* skip the string, honouring escapes */
            for (p++; *p && *p != '"'; p++) {
                if (*p == '\\' && p[1])
                    p++;
                else if (*p == '\n')
                    line++;
            }
            if (!*p)
                break;
        } else if (*p == '[' || *p == '{') {
            depth++;
        } else if (*p == ']' || *p == '}') {
            depth--;
        }
    }
    return lines;
}

int evs__lab_close_last(EvsLabels *self, const char *rest, double fps)
{
    if (self->n == 0)
        return 0;
    EvsLabel *last = &self->v[self->n - 1];
    if (!strcasecmp(last->sym, rest) && self->n >= 2) {
        free(last->sym);
        self->n--;
        return 0;
    }
    last->end = last->start + 1.0 / fps;
    return 0;
}
