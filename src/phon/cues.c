/* Rhubarb Lip Sync mouth cues from phone labels, for animators: each phone
 * gets one of Rhubarb's shapes (A-F, and the extended G, H, X), as its
 * README describes them, consecutive equal shapes merge; written in
 * Rhubarb's TSV, JSON and XML layouts and as Moho/OpenToonz switch data.
 * Rhubarb's own in-between shapes and tweening rules are not reproduced. */
#include "labels_priv.h"

#include <errno.h>
#include <jansson.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

/* ARPAbet phones by the shapes Rhubarb's README names for them. */
static const char *const arpabet_shapes[][2] = {
    {"P", "A"},  {"B", "A"},  {"M", "A"},  {"AA", "D"}, {"AY", "D"}, {"AW", "D"}, {"AE", "C"},
    {"EH", "C"}, {"EY", "C"}, {"AH", "C"}, {"HH", "C"}, {"AO", "E"}, {"ER", "E"}, {"OY", "E"},
    {"UW", "F"}, {"UH", "F"}, {"OW", "F"}, {"W", "F"},  {"F", "G"},  {"V", "G"},  {"L", "H"},
    {"IY", "B"}, {"IH", "B"}, {"AX", "C"}, {"SIL", "X"}};

/* Otherwise by viseme class name: the Neti classes (arpabet, ipa) and the
 * Castilian ones (es). */
static const char *const class_shapes[][2] = {
    {"V1", "D"},          {"V2", "F"},       {"V3", "C"},          {"V4", "B"},
    {"A", "B"},           {"B", "B"},        {"C", "B"},           {"D", "B"},
    {"E", "A"},           {"F", "B"},        {"G", "G"},           {"H", "B"},
    {"S", "X"},           {"a", "D"},        {"e", "C"},           {"i", "B"},
    {"o", "E"},           {"u", "F"},        {"labiodental", "G"}, {"bilabial", "A"},
    {"interdental", "B"}, {"alveolar", "B"}, {"palatal", "B"},     {"velar", "B"},
    {"sil", "X"}};

/* IPA symbols whose shape differs from their class's. */
static const char *const ipa_shapes[][2] = {{"l", "H"}, {"ɫ", "H"}, {"w", "F"}, {"ɔ", "E"},
                                            {"ɜ", "E"}, {"ɝ", "E"}, {"ɚ", "E"}, {"ə", "C"},
                                            {"ʌ", "C"}, {"ɐ", "C"}, {"h", "C"}, {"ɦ", "C"}};

/* Preston Blair names (Rhubarb's --datUsePrestonBlair table, inverted) and
 * Amazon Polly's visemes. */
static const char *const preston_shapes[][2] = {
    {"MBP", "A"}, {"etc", "B"}, {"E", "C"}, {"AI", "D"},   {"O", "E"},
    {"U", "F"},   {"FV", "G"},  {"L", "H"}, {"rest", "X"}, {"WQ", "F"}};
static const char *const polly_shapes[][2] = {
    {"p", "A"}, {"f", "G"}, {"T", "B"}, {"t", "B"}, {"S", "B"},  {"s", "B"},
    {"k", "B"}, {"r", "B"}, {"i", "B"}, {"u", "F"}, {"@", "C"},  {"a", "D"},
    {"e", "C"}, {"E", "C"}, {"o", "F"}, {"O", "E"}, {"sil", "X"}};

/* Rhubarb's stand-ins when extended shapes are not drawn: G -> B, H -> C,
 * X -> A. */
static char basic_shape(char s)
{
    return s == 'G' ? 'B' : s == 'H' ? 'C' : s == 'X' ? 'A' : s;
}

static const char *lookup(const char *const (*tab)[2], size_t n, const char *key, int ci)
{
    for (size_t i = 0; i < n; i++)
        if (ci ? !strcasecmp(tab[i][0], key) : !strcmp(tab[i][0], key))
            return tab[i][1];
    return NULL;
}

int evs_cues_from_phones_new(EvsLabels **out, const EvsLabels *phones, int extended)
{
    EvsPhoneSet *ps = NULL;
    EvsLabels *o = NULL;
    int rc = 0;
    *out = NULL;
    const char *src = phones->source[0] ? phones->source : "labels";
    int is_rhubarb = !strcasecmp(phones->phoneset, "rhubarb");
    if (phones->level == EVS_LEVEL_WORD)
        return evs_fail(EVS_ERR_FORMAT, "labels",
                        "%s: word labels have no mouth shapes; align them to phones first", src);
    const char *name = evs_phoneset_alias(phones->phoneset);
    if (!is_rhubarb) {
        if (!name)
            return evs_fail(EVS_ERR_FORMAT, "labels",
                            "%s: cannot tell mouth shapes for phone set '%s' (arpabet, ipa, es, "
                            "preston, polly-viseme)",
                            src, phones->phoneset[0] ? phones->phoneset : "unknown");
        if ((rc = evs_phoneset_load(&ps, name)) < 0)
            return rc;
    }
    int arpabet = name && !strcmp(name, "arpabet"), ipa = name && !strcmp(name, "ipa");
    int preston = name && !strcmp(name, "preston"), polly = name && !strcmp(name, "polly-viseme");
    if ((rc = evs_labels_new(&o)) < 0)
        goto end;
    o->level = EVS_LEVEL_VISEME;
    snprintf(o->phoneset, sizeof(o->phoneset), "rhubarb");
    snprintf(o->source, sizeof(o->source), "%s", phones->source);
    double t = 0;
    for (int i = 0; i < phones->n; i++) {
        const EvsLabel *l = &phones->v[i];
        const char *shape = NULL;
        char sym[64];
        snprintf(sym, sizeof(sym), "%s", l->sym);
        size_t k = strlen(sym);
        while (arpabet && k && sym[k - 1] >= '0' && sym[k - 1] <= '9')
            sym[--k] = 0; /* stress digits */
        if (is_rhubarb)
            shape = strlen(sym) == 1 && strchr("ABCDEFGHX", sym[0]) ? sym : NULL;
        else if (!strcasecmp(sym, "sil") || !strcasecmp(sym, "sp"))
            shape = "X";
        else if (arpabet)
            shape =
                lookup(arpabet_shapes, sizeof(arpabet_shapes) / sizeof(*arpabet_shapes), sym, 1);
        else if (ipa)
            shape = lookup(ipa_shapes, sizeof(ipa_shapes) / sizeof(*ipa_shapes), sym, 0);
        else if (preston)
            shape =
                lookup(preston_shapes, sizeof(preston_shapes) / sizeof(*preston_shapes), sym, 1);
        else if (polly)
            shape = lookup(polly_shapes, sizeof(polly_shapes) / sizeof(*polly_shapes), sym, 0);
        if (!shape && ps) {
            int c = evs_phoneset_viseme(ps, sym);
            if (c >= 0)
                shape = lookup(class_shapes, sizeof(class_shapes) / sizeof(*class_shapes),
                               evs_phoneset_class_name(ps, c), 0);
        }
        if (!shape) {
            rc = evs_fail(EVS_ERR_NOTFOUND, "labels",
                          "%s:%d: no mouth shape for '%s' (phone set %s)", src, l->line, l->sym,
                          phones->phoneset);
            goto end;
        }
        /* Rhubarb's H is for long L sounds; a short one keeps the teeth shape. */
        if (shape[0] == 'H' && l->end - l->start < 0.08)
            shape = "B";
        char s[2] = {extended ? shape[0] : basic_shape(shape[0]), 0};
        double st = fmax(l->start, t);
        if (st > t + 1e-9) { /* a gap: rest */
            char r[2] = {extended ? 'X' : 'A', 0};
            if (o->n && !strcmp(o->v[o->n - 1].sym, r))
                o->v[o->n - 1].end = st;
            else if ((rc = evs_labels_add(o, t, st, r, 0)) < 0)
                goto end;
        }
        if (o->n && !strcmp(o->v[o->n - 1].sym, s))
            o->v[o->n - 1].end = l->end;
        else if ((rc = evs_labels_add(o, st, l->end, s, 0)) < 0)
            goto end;
        t = l->end;
    }
    *out = o;
    o = NULL;
end:
    evs_labels_free(&o);
    evs_phoneset_free(&ps);
    return rc;
}

/* ---------------------------------------------------------------- writers */

static int write_tsv(FILE *fp, const EvsLabels *c, double dur, int extended)
{
    for (int i = 0; i < c->n; i++)
        fprintf(fp, "%.2f\t%s\n", c->v[i].start, c->v[i].sym);
    /* Rhubarb's last line: the end of the recording, mouth closed. */
    fprintf(fp, "%.2f\t%s\n", floor(dur * 100) / 100, extended ? "X" : "A");
    return 0;
}

static void xml_escape(FILE *fp, const char *s)
{
    for (; *s; s++)
        switch (*s) {
        case '<':
            fputs("&lt;", fp);
            break;
        case '>':
            fputs("&gt;", fp);
            break;
        case '&':
            fputs("&amp;", fp);
            break;
        case '"':
            fputs("&quot;", fp);
            break;
        default:
            fputc(*s, fp);
        }
}

static int write_xml(FILE *fp, const EvsLabels *c, double dur, const char *sound)
{
    fputs("<?xml version=\"1.0\" encoding=\"utf-8\"?>\n<rhubarbResult>\n  <metadata>\n"
          "    <soundFile>",
          fp);
    xml_escape(fp, sound);
    fprintf(fp, "</soundFile>\n    <duration>%.2f</duration>\n  </metadata>\n  <mouthCues>\n",
            floor(dur * 100) / 100);
    for (int i = 0; i < c->n; i++)
        fprintf(fp, "    <mouthCue start=\"%.2f\" end=\"%.2f\">%s</mouthCue>\n", c->v[i].start,
                c->v[i].end, c->v[i].sym);
    fputs("  </mouthCues>\n</rhubarbResult>\n", fp);
    return 0;
}

static int write_json(FILE *fp, const EvsLabels *c, double dur, const char *sound)
{
    /* Rhubarb's layout: two decimals, one cue per line. jansson would
     * print doubles such as 0.05 as 0.050000000000000003. */
    json_t *s = json_string(sound);
    char *esc = s ? json_dumps(s, JSON_ENCODE_ANY) : NULL;
    json_decref(s);
    if (!esc)
        return evs_fail(EVS_ERR_INVAL, "cues", "sound file name is not UTF-8");
    fprintf(fp,
            "{\n  \"metadata\": {\n    \"soundFile\": %s,\n    \"duration\": %.2f\n  },\n"
            "  \"mouthCues\": [\n",
            esc, floor(dur * 100) / 100);
    free(esc);
    for (int i = 0; i < c->n; i++)
        fprintf(fp, "    { \"start\": %.2f, \"end\": %.2f, \"value\": \"%s\" }%s\n", c->v[i].start,
                c->v[i].end, c->v[i].sym, i + 1 < c->n ? "," : "");
    fputs("  ]\n}\n", fp);
    return 0;
}

static int write_dat(FILE *fp, const EvsLabels *c, double fps, int preston)
{
    static const char *const pb[][2] = {{"A", "MBP"}, {"B", "etc"}, {"C", "E"},
                                        {"D", "AI"},  {"E", "O"},   {"F", "U"},
                                        {"G", "FV"},  {"H", "L"},   {"X", "rest"}};
    fputs("MohoSwitch1\n", fp);
    long last = 0;
    for (int i = 0; i < c->n; i++) {
        long f = lround(c->v[i].start * fps) + 1; /* frames are 1-based */
        if (f <= last)
            continue; /* shorter than a frame at this rate */
        const char *name = c->v[i].sym;
        for (size_t k = 0; preston && k < sizeof(pb) / sizeof(*pb); k++)
            if (!strcmp(pb[k][0], name))
                name = pb[k][1];
        fprintf(fp, "%ld %s\n", f, name);
        last = f;
    }
    return 0;
}

const char *evs_cues_format_for_path(const char *path)
{
    const char *dot = strrchr(path, '.');
    if (!dot)
        return NULL;
    if (!strcasecmp(dot, ".tsv") || !strcasecmp(dot, ".txt"))
        return "tsv";
    if (!strcasecmp(dot, ".json"))
        return "json";
    if (!strcasecmp(dot, ".xml"))
        return "xml";
    if (!strcasecmp(dot, ".dat"))
        return "dat";
    return NULL;
}

int evs_cues_save(const char *path, const EvsLabels *cues, const EvsCuesWriteOpts *opts)
{
    EvsCuesWriteOpts def = {0};
    if (!opts)
        opts = &def;
    const char *fmt = opts->format ? opts->format : evs_cues_format_for_path(path);
    if (!fmt)
        return evs_fail(EVS_ERR_USAGE, "cues",
                        "%s: cannot tell the format from the name (.tsv, .json, .xml, .dat)", path);
    if (strcmp(fmt, "tsv") && strcmp(fmt, "json") && strcmp(fmt, "xml") && strcmp(fmt, "dat"))
        return evs_fail(EVS_ERR_USAGE, "cues", "unknown cue format '%s' (tsv, json, xml, dat)",
                        fmt);
    double dur = opts->duration > 0 ? opts->duration : cues->n ? cues->v[cues->n - 1].end : 0;
    EvsAtomic *at = NULL;
    FILE *fp = NULL;
    int rc;
    if ((rc = evs_atomic_new(&at, path, "cues")) < 0)
        return rc;
    if ((rc = evs_atomic_file(at, &fp, "w")) < 0)
        goto end;
    const char *sound = opts->sound_file ? opts->sound_file : "";
    rc = !strcmp(fmt, "tsv")    ? write_tsv(fp, cues, dur, opts->extended)
         : !strcmp(fmt, "json") ? write_json(fp, cues, dur, sound)
         : !strcmp(fmt, "xml")  ? write_xml(fp, cues, dur, sound)
                               : write_dat(fp, cues, opts->fps > 0 ? opts->fps : 24, opts->preston);
    if (rc >= 0)
        rc = evs_atomic_commit(&at);
end:
    evs_atomic_abort(&at);
    return rc;
}

/* ------------------------------------------------------------ cues in */

/* A phone of each shape's viseme class, per target set: the documented
 * A-H, X -> class map (docs/LABELS.md). A closed lips (bilabials), B
 * clenched teeth (alveolars), C open (EH, AE), D wide (AA), E slightly
 * rounded (AO, ER), F puckered (UW, OW), G lip on teeth (F, V), H tongue
 * up (L), X rest (silence). */
static const char *const cue_phones[][10] = {
    /* set        A    B    C     D     E     F     G    H    X */
    {"arpabet", "P", "T", "EH", "AA", "AO", "UW", "F", "L", "sil"},
    {"ipa", "p", "t", "ɛ", "ɑ", "ɔ", "u", "f", "l", "sil"},
    {"es", "p", "t", "e", "a", "o", "u", "f", "l", "sil"},
};

int evs_labels_from_cues_new(EvsLabels **out, const EvsLabels *cues, const char *phoneset)
{
    const char *name = evs_phoneset_alias(phoneset);
    const char *const *row = NULL;
    int rc;
    *out = NULL;
    for (size_t i = 0; name && i < sizeof(cue_phones) / sizeof(*cue_phones); i++)
        if (!strcmp(cue_phones[i][0], name))
            row = cue_phones[i];
    if (!row)
        return evs_fail(EVS_ERR_UNSUPPORTED, "labels",
                        "mouth cues cannot drive a model of phone set '%s' (arpabet, ipa, es)",
                        phoneset);
    EvsLabels *o = NULL;
    if ((rc = evs_labels_new(&o)) < 0)
        return rc;
    o->level = EVS_LEVEL_PHONE;
    snprintf(o->phoneset, sizeof(o->phoneset), "%s", name);
    snprintf(o->format, sizeof(o->format), "%s", cues->format);
    snprintf(o->source, sizeof(o->source), "%s", cues->source);
    for (int i = 0; i < cues->n; i++) {
        const EvsLabel *l = &cues->v[i];
        const char *p = strchr("ABCDEFGHX", l->sym[0]);
        if (!l->sym[0] || l->sym[1] || !p) {
            evs_labels_free(&o);
            return evs_fail(EVS_ERR_FORMAT, "labels",
                            "%s:%d: '%s' is not a Rhubarb mouth shape "
                            "(A-H, X)",
                            cues->source, l->line, l->sym);
        }
        if ((rc = evs_labels_add(o, l->start, l->end, row[1 + (p - "ABCDEFGHX")], l->line)) < 0) {
            evs_labels_free(&o);
            return rc;
        }
    }
    *out = o;
    return 0;
}
