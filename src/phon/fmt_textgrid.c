/* Praat TextGrid, long and short text formats (Praat manual, "TextGrid file
 * formats"): both are the same stream of free-standing numbers, "strings"
 * and <flags>; everything else ("xmin =", "item [1]:") is decoration that
 * Praat skips, and so do we. Writers: long format, one interval tier or several. */
#include "labels_priv.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

typedef enum { TOK_NUM, TOK_STR, TOK_FLAG } TokType;

typedef struct Tok {
    TokType type;
    char *s; /* TOK_STR: unescaped, NUL-terminated (in the text buffer) */
    double num;
    int line;
} Tok;

typedef struct Toks {
    Tok *v;
    int n, cap, pos;
} Toks;

static int push(Toks *t, Tok k)
{
    int rc = EVS_ARRAY_GROW(t->v, t->cap, t->n + 1);
    if (rc < 0)
        return rc;
    t->v[t->n++] = k;
    return 0;
}

static int tokenize(EvsLabels *self, char *p, Toks *t)
{
    int line = 1, rc;
    while (*p) {
        if (*p == '\n') {
            line++;
            p++;
        } else if (isspace((unsigned char)*p)) {
            p++;
        } else if (*p == '!') { /* comment to the end of the line */
            while (*p && *p != '\n')
                p++;
        } else if (*p == '"') {
            /* A string; "" inside stands for one quote. Unescape in place. */
            int l0 = line;
            char *w = ++p, *s = w;
            for (;;) {
                if (!*p)
                    return evs__lab_fail(self, l0, EVS_ERR_FORMAT, "unterminated string");
                if (*p == '"') {
                    if (p[1] == '"') {
                        *w++ = '"';
                        p += 2;
                        continue;
                    }
                    p++;
                    break;
                }
                if (*p == '\n')
                    line++;
                *w++ = *p++;
            }
            *w = 0;
            if ((rc = push(t, (Tok){TOK_STR, s, 0, l0})) < 0)
                return rc;
        } else {
            char *s = p;
            while (*p && !isspace((unsigned char)*p))
                p++;
            size_t n = (size_t)(p - s);
            char num[64];
            double v;
            rc = 0;
            if (n >= 2 && s[0] == '<' && s[n - 1] == '>') {
                /* <exists> / <absent>: num 1 / 0 */
                rc = push(t, (Tok){TOK_FLAG, NULL, n == 8 && !strncmp(s, "<exists>", 8), line});
            } else if (n < sizeof(num)) {
                memcpy(num, s, n);
                num[n] = 0;
                if (evs__lab_number(&v, num))
                    rc = push(t, (Tok){TOK_NUM, NULL, v, line});
            }
            /* anything else is decoration: "xmin", "=", "item", "[1]:" */
            if (rc < 0)
                return rc;
        }
    }
    return 0;
}

static int expect(EvsLabels *self, Toks *t, TokType type, const char *what, Tok **out)
{
    if (t->pos >= t->n)
        return evs__lab_fail(self, t->n ? t->v[t->n - 1].line : 1, EVS_ERR_TRUNCATED,
                             "file ends where %s was expected", what);
    Tok *k = &t->v[t->pos++];
    if (k->type != type)
        return evs__lab_fail(self, k->line, EVS_ERR_FORMAT, "expected %s", what);
    *out = k;
    return 0;
}

static int expect_count(EvsLabels *self, Toks *t, const char *what, int *out)
{
    Tok *k = NULL;
    int rc = expect(self, t, TOK_NUM, what, &k);
    if (rc < 0)
        return rc;
    /* Each item needs at least two tokens, which bounds any honest count. */
    if (k->num < 0 || k->num != floor(k->num) || k->num > (double)(t->n - t->pos))
        return evs__lab_fail(self, k->line, EVS_ERR_FORMAT, "bad %s %g", what, k->num);
    *out = (int)k->num;
    return 0;
}

typedef struct TierInfo {
    const char *cls, *name;
    int first_tok; /* index of the first interval token */
    int count, line;
} TierInfo;

static const char *const phone_names[] = {"phones",  "phone", "phonemes", "phoneme", "segments",
                                          "segment", "phon",  "mau",      NULL};
static const char *const word_names[] = {"words", "word", "ort", "orthography", NULL};
static const char *const viseme_names[] = {"visemes", "viseme", "mouth", "mouthcues", NULL};

/* Tier name matches a list, also as MFA's "speaker - phones". */
static int name_in(const char *name, const char *const *list)
{
    const char *dash = strstr(name, " - ");
    const char *tail = dash ? dash + 3 : NULL;
    for (int i = 0; list[i]; i++)
        if (!strcasecmp(name, list[i]) || (tail && !strcasecmp(tail, list[i])))
            return 1;
    return 0;
}

int evs__read_textgrid(EvsLabels *self, char *text, size_t len, const EvsLabelReadOpts *opts)
{
    (void)len;
    Toks t = {0};
    TierInfo *tiers = NULL;
    Tok *k, *a, *b, *s;
    int rc, ntiers = 0;
    if ((rc = tokenize(self, text, &t)) < 0)
        goto end;
    if ((rc = expect(self, &t, TOK_STR, "\"ooTextFile\"", &k)) < 0)
        goto end;
    /* Praat before 4.x wrote "ooTextFile short" for the short format. */
    if (strcmp(k->s, "ooTextFile") && strcmp(k->s, "ooTextFile short")) {
        rc = evs__lab_fail(self, k->line, EVS_ERR_FORMAT, "\"%s\" is not a Praat text file%s", k->s,
                           strstr(k->s, "Binary") ? " (save as text from Praat)" : "");
        goto end;
    }
    if ((rc = expect(self, &t, TOK_STR, "\"TextGrid\"", &k)) < 0)
        goto end;
    if (strcmp(k->s, "TextGrid")) {
        rc = evs__lab_fail(self, k->line, EVS_ERR_FORMAT, "object class is \"%s\", not TextGrid",
                           k->s);
        goto end;
    }
    if ((rc = expect(self, &t, TOK_NUM, "xmin", &a)) < 0 ||
        (rc = expect(self, &t, TOK_NUM, "xmax", &b)) < 0 ||
        (rc = expect(self, &t, TOK_FLAG, "<exists>", &k)) < 0)
        goto end;
    if (k->num != 0 && (rc = expect_count(self, &t, "tier count", &ntiers)) < 0)
        goto end;
    tiers = calloc((size_t)ntiers + 1, sizeof(*tiers));
    if (!tiers) {
        rc = evs_fail(EVS_ERR_NOMEM, "labels", "out of memory");
        goto end;
    }
    for (int i = 0; i < ntiers; i++) {
        TierInfo *ti = &tiers[i];
        Tok *c, *nm;
        if ((rc = expect(self, &t, TOK_STR, "a tier class", &c)) < 0 ||
            (rc = expect(self, &t, TOK_STR, "a tier name", &nm)) < 0 ||
            (rc = expect(self, &t, TOK_NUM, "tier xmin", &a)) < 0 ||
            (rc = expect(self, &t, TOK_NUM, "tier xmax", &b)) < 0 ||
            (rc = expect_count(self, &t, "interval count", &ti->count)) < 0)
            goto end;
        ti->cls = c->s;
        ti->name = nm->s;
        ti->line = nm->line;
        ti->first_tok = t.pos;
        int interval = !strcmp(c->s, "IntervalTier");
        if (!interval && strcmp(c->s, "TextTier")) {
            rc = evs__lab_fail(self, c->line, EVS_ERR_FORMAT, "unknown tier class \"%s\"", c->s);
            goto end;
        }
        for (int j = 0; j < ti->count; j++) {
            if ((rc = expect(self, &t, TOK_NUM, "a time", &a)) < 0 ||
                (interval && (rc = expect(self, &t, TOK_NUM, "an interval end", &b)) < 0) ||
                (rc = expect(self, &t, TOK_STR, "a label text", &s)) < 0)
                goto end;
        }
    }
    /* Choose the tier: --tier, else a phone tier, else a word tier. */
    int pick = -1;
    for (int pass = 0; pass < 4 && pick < 0; pass++)
        for (int i = 0; i < ntiers && pick < 0; i++) {
            const char *n = tiers[i].name;
            if (strcmp(tiers[i].cls, "IntervalTier"))
                continue;
            if ((pass == 0 && opts->tier && !strcmp(n, opts->tier)) ||
                (!opts->tier && pass == 1 && name_in(n, phone_names)) ||
                (!opts->tier && pass == 2 && name_in(n, viseme_names)) ||
                (!opts->tier && pass == 3 && name_in(n, word_names)))
                pick = i;
        }
    if (pick < 0) {
        char names[400] = "";
        for (int i = 0; i < ntiers; i++) {
            size_t l = strlen(names);
            snprintf(names + l, sizeof(names) - l, "%s\"%s\"", i ? ", " : "", tiers[i].name);
        }
        /* Point at the first tier's name, where a phone tier would be. */
        int line = ntiers ? tiers[0].line : 1;
        if (opts->tier)
            rc = evs__lab_fail(self, line, EVS_ERR_NOTFOUND,
                               "no interval tier named \"%s\" (tiers: %s)", opts->tier,
                               ntiers ? names : "none");
        else
            rc = evs__lab_fail(self, line, EVS_ERR_NOTFOUND,
                               "no phone or word tier (tiers: %s); name one with --tier",
                               ntiers ? names : "none");
        goto end;
    }
    const char *n = tiers[pick].name;
    self->level = name_in(n, word_names)     ? EVS_LEVEL_WORD
                  : name_in(n, viseme_names) ? EVS_LEVEL_VISEME
                                             : EVS_LEVEL_PHONE;
    t.pos = tiers[pick].first_tok;
    for (int j = 0; j < tiers[pick].count; j++) {
        a = &t.v[t.pos++];
        b = &t.v[t.pos++];
        s = &t.v[t.pos++];
        for (char *c = s->s; *c; c++)
            if (*c == '\n' || *c == '\r' || *c == '\t')
                *c = ' ';
        const char *sym = evs__lab_trim(s->s);
        if ((rc = evs_labels_add(self, a->num, b->num, *sym ? sym : EVS_SIL, a->line)) < 0)
            goto end;
    }
end:
    free(tiers);
    free(t.v);
    return rc;
}

/* Shortest decimal that reads back as the same double. */
static void put_num(FILE *fp, const char *pre, double v)
{
    char b[40];
    snprintf(b, sizeof(b), "%.15g", v);
    if (strtod(b, NULL) != v)
        snprintf(b, sizeof(b), "%.17g", v);
    fprintf(fp, "%s%s \n", pre, b);
}

static void put_str(FILE *fp, const char *pre, const char *s)
{
    fprintf(fp, "%s\"", pre);
    for (; *s; s++) {
        if (*s == '"')
            fputc('"', fp);
        fputc(*s, fp);
    }
    fputs("\" \n", fp);
}

/* One interval tier, item @p k of a long TextGrid spanning [0, xmax]. */
static void write_tier(FILE *fp, const EvsLabels *self, const char *tier, int k, double xmax)
{
    /* Praat tiers cover [xmin, xmax] without gaps: gaps become "" intervals. */
    int count = 0;
    double t = 0;
    for (int i = 0; i < self->n; i++) {
        if (self->v[i].start > t)
            count++;
        count++;
        t = self->v[i].end;
    }
    if (t < xmax)
        count++;
    fprintf(fp, "    item [%d]:\n", k);
    put_str(fp, "        class = ", "IntervalTier");
    put_str(fp, "        name = ", tier);
    put_num(fp, "        xmin = ", 0);
    put_num(fp, "        xmax = ", xmax);
    fprintf(fp, "        intervals: size = %d \n", count);
    int j = 0;
    t = 0;
    for (int i = 0; i < self->n; i++) {
        const EvsLabel *l = &self->v[i];
        if (l->start > t) {
            fprintf(fp, "        intervals [%d]:\n", ++j);
            put_num(fp, "            xmin = ", t);
            put_num(fp, "            xmax = ", l->start);
            put_str(fp, "            text = ", "");
        }
        fprintf(fp, "        intervals [%d]:\n", ++j);
        put_num(fp, "            xmin = ", l->start);
        put_num(fp, "            xmax = ", l->end);
        /* Silence is an empty interval in Praat and MFA; the reader maps it back. */
        put_str(fp, "            text = ", strcmp(l->sym, EVS_SIL) ? l->sym : "");
        t = l->end;
    }
    if (t < xmax) {
        fprintf(fp, "        intervals [%d]:\n", ++j);
        put_num(fp, "            xmin = ", t);
        put_num(fp, "            xmax = ", xmax);
        put_str(fp, "            text = ", "");
    }
}

static void write_head(FILE *fp, double xmax, int ntiers)
{
    fputs("File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n\n", fp);
    put_num(fp, "xmin = ", 0);
    put_num(fp, "xmax = ", xmax);
    fprintf(fp, "tiers? <exists> \nsize = %d \nitem []: \n", ntiers);
}

int evs__write_textgrid(FILE *fp, const EvsLabels *self)
{
    double xmax = self->n ? self->v[self->n - 1].end : 0;
    const char *tier = self->level == EVS_LEVEL_WORD     ? "words"
                       : self->level == EVS_LEVEL_VISEME ? "visemes"
                                                         : "phones";
    write_head(fp, xmax, 1);
    write_tier(fp, self, tier, 1, xmax);
    return 0;
}

int evs_labels_save_textgrid(const char *path, const EvsLabels *const *tiers,
                             const char *const *names, int ntiers)
{
    EvsAtomic *at = NULL;
    FILE *fp = NULL;
    int rc;
    double xmax = 0;
    for (int k = 0; k < ntiers; k++)
        if (tiers[k]->n)
            xmax = fmax(xmax, tiers[k]->v[tiers[k]->n - 1].end);
    if ((rc = evs_atomic_new(&at, path, "labels")) < 0)
        return rc;
    if ((rc = evs_atomic_file(at, &fp, "w")) < 0)
        goto end;
    write_head(fp, xmax, ntiers);
    for (int k = 0; k < ntiers; k++)
        write_tier(fp, tiers[k], names[k], k + 1, xmax);
    rc = evs_atomic_commit(&at);
end:
    evs_atomic_abort(&at);
    return rc;
}
