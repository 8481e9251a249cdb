/* Labels for an isolated-word corpus recording (paper III-B) without hand
 * labelling, for `evs label-corpus` and `evs record`: VAD segments matched
 * to the prompted words of WORDS.txt, split into phones by evs_align_new. */
#include "evs_app.h"
#include "evs_corpus.h"
#include "evs_media.h"
#include "evs_phon.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The words must be a designed list: every syllable in the inventory, so
 * that the corpus covers what the model needs. */
int evs_app_words_load(EvsCorpusWords **out, const char *path)
{
    EvsInventory *inv = NULL;
    int *syl = NULL, rc;
    *out = NULL;
    /* One read: the list's own "# inventory:" names the syllables' set. */
    if ((rc = evs_corpus_words_load(out, path)) < 0 ||
        (rc = evs_inventory_load_lang(&inv, (*out)->lang)) < 0)
        goto end;
    rc = evs_corpus_words_syllables(*out, &syl, inv, path);
end:
    free(syl);
    evs_inventory_free(&inv);
    if (rc < 0)
        evs_corpus_words_free(out);
    return rc;
}

static int write_report(const char *path, const EvsCorpusWords *w, const EvsCorpusReport *r)
{
    EvsAtomic *a = NULL;
    int rc = evs_atomic_new(&a, path, "label-corpus");
    if (rc < 0)
        return rc;
    FILE *f;
    if ((rc = evs_atomic_file(a, &f, "w")) < 0) {
        evs_atomic_abort(&a);
        return rc;
    }
    fprintf(f, "# start\tend\tstatus\tword\n");
    for (int i = 0; i < r->nitems; i++)
        fprintf(f, "%.3f\t%.3f\t%s\t%s\n", r->items[i].start, r->items[i].end,
                evs_match_kind_name(r->items[i].kind),
                r->items[i].word >= 0 ? w->word[r->items[i].word] : "-");
    return evs_atomic_commit(&a);
}

int evs_app_label_corpus(const char *media, const EvsCorpusWords *w, const char *timeline_path,
                         const char *method_s, const char *out, const char *report_path,
                         int partial)
{
    float *pcm = NULL;
    int64_t n = 0;
    EvsLabels *tl = NULL, *ph = NULL;
    EvsCorpusReport rep = {0};
    EvsAlignMethod method;
    int rc, lrc;
    if ((rc = evs_align_method_parse(&method, method_s)) < 0)
        goto end;
    /* the outputs first: a bad --report path failed only after the work */
    if ((rc = evs_output_check(out, "label-corpus")) < 0 ||
        (report_path && (rc = evs_output_check(report_path, "label-corpus")) < 0))
        goto end;
    if (timeline_path && (rc = evs_labels_load(&tl, timeline_path, NULL)) < 0)
        goto end;
    if ((rc = evs_audio_load(&pcm, &n, media, 16000, 1)) < 0)
        goto end;
    EvsAlignOpts ao = {.lang = w->lang, .method = method};
    lrc = evs_corpus_label_pcm_new(&ph, &rep, pcm, n, media, w, tl, &ao);
    if (lrc < 0 && !ph) {
        rc = lrc;
        goto end;
    }
    /* Every mismatch with its time, so the user can redo those words, as
     * warnings before the one error line. */
    int fails = lrc < 0 && !partial;
    for (int i = 0; i < rep.nitems; i++) {
        const EvsCorpusMatch *m = &rep.items[i];
        char line[1024];
        if (m->kind == EVS_MATCH_COUNT)
            snprintf(line, sizeof(line),
                     "%s: %d speech segments for %d words between %.2f and %.2f s; give "
                     "--timeline to tell which word is missing or extra",
                     media, rep.nsegments, w->n, m->start, m->end);
        else if (m->kind != EVS_MATCH_OK)
            snprintf(line, sizeof(line), "%s: %.2f-%.2f s: %s %s", media, m->start, m->end,
                     evs_match_kind_name(m->kind),
                     m->word >= 0 ? w->word[m->word] : "speech (no prompt)");
        else
            continue;
        evs_warn("label-corpus", "%s", line);
    }
    /* The labeller's message must not mask a failure of the report. */
    EvsErrorSaved why;
    evs_error_save(&why);
    evs_error_clear();
    if (report_path && (rc = write_report(report_path, w, &rep)) < 0)
        goto end;
    if (fails) {
        rc = evs_error_restore(&why, lrc);
        goto end;
    }
    evs_error_clear();
    snprintf(ph->phoneset, sizeof(ph->phoneset), "%s",
             !strcmp(w->lang, "es") ? "sampa-es" : ph->phoneset);
    if ((rc = evs_labels_save(out, ph, NULL)) < 0)
        goto end;
    evs_info("label-corpus: %s: %d of %d words labelled (%d speech segments, %d redone), %d "
             "phones (%s), %d mismatch(es)\n",
             media, rep.nmatched, w->n, rep.nsegments, rep.nredone, ph->n,
             evs_align_method_name(rep.align.method_used), rep.nmismatch);
end:
    free(pcm);
    evs_labels_free(&tl);
    evs_labels_free(&ph);
    evs_corpus_report_clear(&rep);
    return rc;
}
