/* Geodesic distances of paper II-C: the graph G(k,l) = ||c_k - c_l||^beta
 * of eq. 4 over the real projected mouth vectors, and Dijkstra on it --
 * O(n^2) array Dijkstra for the complete graph, binary-heap Dijkstra for the
 * k-nearest-neighbour approximation used on large corpora.
 */
#include "geodesic.h"

#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "evs_linalg.h"

/* Links from each point to other groups (recordings): the nearest point of
 * each of this many nearest groups. */
#define GROUP_LINKS 16

/* Above this many nodes the complete graph's weights are computed on the fly
 * instead of cached (8192^2 floats = 256 MB). */
#define DENSE_CACHE_MAX 8192

struct EvsGeoGraph {
    int n, dim, knn, gabriel;
    int *group, ngroups; /* optional recording id per point */
    double beta;
    float *x;  /* dim x n, contiguous columns */
    float *w;  /* complete graph: n x n weight cache or NULL */
    int *off;  /* knn graph: CSR offsets, n + 1 */
    int *adj;  /* neighbours */
    float *wt; /* edge weights */
};

static double sqdist(const float *a, const float *b, int dim)
{
    double s = 0;
    for (int i = 0; i < dim; i++) {
        double d = (double)a[i] - b[i];
        s += d * d;
    }
    return s;
}

static double weight_of(double d2, double beta)
{
    return beta == 2.0 ? d2 : pow(d2, 0.5 * beta);
}

/* ------------------------------------------------------- kNN building */

typedef struct Edge {
    int a, b;
} Edge;

static int uf_find(int *p, int i)
{
    while (p[i] != i) {
        p[i] = p[p[i]];
        i = p[i];
    }
    return i;
}

/* Edge counts are int64 (nodes x neighbours can pass INT_MAX on long
 * recordings), so the edge list grows here rather than by EVS_ARRAY_GROW. */
static int push_edge(Edge **edges, int64_t *ne, int64_t *cap, int a, int b)
{
    if (*ne == *cap) {
        int64_t nc = *cap * 2 + 16;
        Edge *t = realloc(*edges, sizeof(Edge) * (size_t)nc);
        if (!t)
            return evs_fail(EVS_ERR_NOMEM, "synth", "out of memory for the neighbour graph");
        *edges = t, *cap = nc;
    }
    (*edges)[(*ne)++] = (Edge){a, b};
    return 0;
}

/* k nearest neighbours of every point by brute force: squared distances come
 * from one GEMM per block of columns (|a|^2 + |b|^2 - 2 a.b), which is the
 * only part that grows as n^2. */
static int knn_edges(const EvsGeoGraph *g, Edge **edges_out, int64_t *nedges_out, int64_t *cap_out)
{
    int rc = 0, n = g->n, dim = g->dim, k = g->knn < n - 1 ? g->knn : n - 1;
    int block = 256;
    EvsMat *X = NULL, *G = NULL, *A = NULL;
    double *norm = malloc(sizeof(double) * n);
    int *best = malloc(sizeof(int) * (size_t)k);
    double *bestd = malloc(sizeof(double) * (size_t)k);
    int64_t ne = 0, cap = (int64_t)n * (k > 0 ? k : 1);
    Edge *edges = malloc(sizeof(Edge) * (size_t)cap);
    int *gbest = g->group ? malloc(sizeof(int) * (size_t)g->ngroups) : NULL;
    int lbest[GROUP_LINKS];
    double lbestd[GROUP_LINKS];
    double *gbestd = g->group ? malloc(sizeof(double) * (size_t)g->ngroups) : NULL;
    if (!norm || !best || !bestd || !edges || (g->group && (!gbest || !gbestd))) {
        rc = evs_fail(EVS_ERR_NOMEM, "synth", "out of memory for the neighbour graph");
        goto end;
    }
    if ((rc = evs_mat_new(&X, dim, n)) < 0 || (rc = evs_mat_new(&G, n, block)) < 0)
        goto end;
    for (int j = 0; j < n; j++) {
        double s = 0;
        for (int i = 0; i < dim; i++) {
            double v = g->x[(size_t)j * dim + i];
            EVS_M(X, i, j) = v;
            s += v * v;
        }
        norm[j] = s;
    }
    for (int c0 = 0; c0 < n && k > 0; c0 += block) {
        int nb = n - c0 < block ? n - c0 : block;
        EvsMat Gv = {.rows = n, .cols = nb, .ld = n, .data = G->data};
        if ((rc = evs_mat_view_cols_new(&A, X, c0, nb)) < 0)
            goto end;
        if ((rc = evs_gemm(EVS_TRANS, EVS_NOTRANS, 1.0, X, A, 0.0, &Gv)) < 0)
            goto end;
        evs_mat_free(&A);
        for (int r = 0; r < nb; r++) {
            int self = c0 + r, nbest = 0;
            const double *col = G->data + (size_t)r * n;
            if (g->group)
                for (int q = 0; q < g->ngroups; q++)
                    gbest[q] = -1, gbestd[q] = INFINITY;
            for (int j = 0; j < n; j++) {
                if (j == self)
                    continue;
                double d = norm[self] + norm[j] - 2 * col[j];
                if (g->group && g->group[j] != g->group[self] && d < gbestd[g->group[j]])
                    gbestd[g->group[j]] = d, gbest[g->group[j]] = j;
                if (nbest == k && d >= bestd[k - 1])
                    continue;
                int p = nbest < k ? nbest++ : k - 1;
                while (p > 0 && bestd[p - 1] > d) {
                    bestd[p] = bestd[p - 1];
                    best[p] = best[p - 1];
                    p--;
                }
                bestd[p] = d;
                best[p] = j;
            }
            const float *xa = g->x + (size_t)self * dim;
            for (int q = 0; q < nbest; q++) {
                if (g->gabriel) {
                    /* (a, b) is useless to every shortest path when some m
                     * lies in its diametral ball: |a-m|^2 + |m-b|^2 < |a-b|^2
                     * makes a-m-b cheaper for any beta >= 2. Such an m is
                     * nearer to a than b, hence earlier in this list, so the
                     * test is exact for the candidates. */
                    const float *xb = g->x + (size_t)best[q] * dim;
                    double dab = sqdist(xa, xb, dim);
                    int killed = 0;
                    for (int i = 0; i < q && !killed; i++) {
                        const float *xm = g->x + (size_t)best[i] * dim;
                        double dam = sqdist(xa, xm, dim);
                        if (dam < dab && dam + sqdist(xm, xb, dim) < dab)
                            killed = 1;
                    }
                    if (killed)
                        continue;
                }
                if ((rc = push_edge(&edges, &ne, &cap, self, best[q])) < 0)
                    goto end;
            }
            /* long-range candidates: the nearest point of each of the
             * GROUP_LINKS nearest other groups (recordings), kept unless a
             * near point already shortcuts them. Bounding the count keeps
             * the degree flat as recordings are added. */
            int nlinks = 0;
            for (int q = 0; g->group && q < g->ngroups; q++) {
                if (gbest[q] < 0)
                    continue;
                if (nlinks == GROUP_LINKS && gbestd[q] >= lbestd[GROUP_LINKS - 1])
                    continue;
                int p = nlinks < GROUP_LINKS ? nlinks++ : GROUP_LINKS - 1;
                while (p > 0 && lbestd[p - 1] > gbestd[q]) {
                    lbestd[p] = lbestd[p - 1];
                    lbest[p] = lbest[p - 1];
                    p--;
                }
                lbestd[p] = gbestd[q];
                lbest[p] = gbest[q];
            }
            for (int q = 0; q < nlinks; q++) {
                int b = lbest[q];
                const float *xb = g->x + (size_t)b * dim;
                double dab = sqdist(xa, xb, dim);
                int killed = 0, dup = 0;
                for (int i = 0; i < nbest && !killed && !dup; i++) {
                    const float *xm = g->x + (size_t)best[i] * dim;
                    double dam = sqdist(xa, xm, dim);
                    dup = best[i] == b;
                    if (g->gabriel && dam < dab && dam + sqdist(xm, xb, dim) < dab)
                        killed = 1;
                }
                if (killed || dup)
                    continue;
                if ((rc = push_edge(&edges, &ne, &cap, self, b)) < 0)
                    goto end;
            }
        }
    }
    *edges_out = edges;
    *nedges_out = ne;
    *cap_out = cap;
    edges = NULL;
end:
    evs_mat_free(&A);
    evs_mat_free(&X);
    evs_mat_free(&G);
    free(norm);
    free(best);
    free(bestd);
    free(edges);
    free(gbest);
    free(gbestd);
    return rc;
}

/* A symmetrised kNN graph can fall apart into islands (e.g. one clip's
 * silence far from everything else); Dijkstra would then report infinite
 * distances. Join every island but the largest to its nearest outside
 * point until one component is left (a Boruvka-like merge). */
static int connect_components(const EvsGeoGraph *g, Edge **edges, int64_t *ne, int64_t *cap)
{
    int rc = 0, n = g->n;
    int *par = malloc(sizeof(int) * n), *size = calloc(n, sizeof(int));
    int *bestj = malloc(sizeof(int) * n), *besti = malloc(sizeof(int) * n);
    double *bestd = malloc(sizeof(double) * n);
    if (!par || !size || !bestj || !besti || !bestd) {
        rc = evs_fail(EVS_ERR_NOMEM, "synth", "out of memory for the neighbour graph");
        goto end;
    }
    for (int i = 0; i < n; i++)
        par[i] = i;
    for (int64_t e = 0; e < *ne; e++) {
        int a = uf_find(par, (*edges)[e].a), b = uf_find(par, (*edges)[e].b);
        if (a != b)
            par[a] = b;
    }
    for (;;) {
        memset(size, 0, sizeof(int) * n);
        int ncomp = 0, big = -1;
        for (int i = 0; i < n; i++) {
            int r = uf_find(par, i);
            if (size[r]++ == 0)
                ncomp++;
            if (big < 0 || size[r] > size[big])
                big = r;
        }
        if (ncomp <= 1)
            break;
        for (int i = 0; i < n; i++)
            bestd[i] = INFINITY, bestj[i] = besti[i] = -1;
        for (int i = 0; i < n; i++) {
            int ri = uf_find(par, i);
            if (ri == big)
                continue;
            const float *xi = g->x + (size_t)i * g->dim;
            for (int j = 0; j < n; j++) {
                if (uf_find(par, j) == ri)
                    continue;
                double d = sqdist(xi, g->x + (size_t)j * g->dim, g->dim);
                if (d < bestd[ri])
                    bestd[ri] = d, besti[ri] = i, bestj[ri] = j;
            }
        }
        for (int r = 0; r < n; r++) {
            if (besti[r] < 0)
                continue;
            if ((rc = push_edge(edges, ne, cap, besti[r], bestj[r])) < 0)
                goto end;
            int a = uf_find(par, besti[r]), b = uf_find(par, bestj[r]);
            if (a != b)
                par[a] = b;
        }
    }
end:
    free(par);
    free(size);
    free(bestj);
    free(besti);
    free(bestd);
    return rc;
}

static int cmp_int(const void *a, const void *b)
{
    int x = *(const int *)a, y = *(const int *)b;
    return (x > y) - (x < y);
}

static int build_knn(EvsGeoGraph *g)
{
    Edge *edges = NULL;
    int64_t ne = 0, cap = 0;
    int rc, n = g->n;
    int *deg = NULL, *fill = NULL;
    if ((rc = knn_edges(g, &edges, &ne, &cap)) < 0)
        goto end;
    if ((rc = connect_components(g, &edges, &ne, &cap)) < 0)
        goto end;
    deg = calloc((size_t)n + 1, sizeof(int));
    fill = calloc((size_t)n, sizeof(int));
    if (!deg || !fill || ne * 2 > INT32_MAX) {
        rc = evs_fail(EVS_ERR_NOMEM, "synth", "out of memory for the neighbour graph");
        goto end;
    }
    for (int64_t e = 0; e < ne; e++)
        deg[edges[e].a]++, deg[edges[e].b]++;
    g->off = malloc(sizeof(int) * ((size_t)n + 1));
    g->adj = malloc(sizeof(int) * (size_t)(2 * ne + 1));
    if (!g->off || !g->adj) {
        rc = evs_fail(EVS_ERR_NOMEM, "synth", "out of memory for the neighbour graph");
        goto end;
    }
    g->off[0] = 0;
    for (int i = 0; i < n; i++)
        g->off[i + 1] = g->off[i] + deg[i];
    for (int64_t e = 0; e < ne; e++) {
        int a = edges[e].a, b = edges[e].b;
        g->adj[g->off[a] + fill[a]++] = b;
        g->adj[g->off[b] + fill[b]++] = a;
    }
    /* sort and drop duplicates (i in j's list and j in i's), compacting */
    int w = 0;
    for (int i = 0; i < n; i++) {
        int s = g->off[i], e = g->off[i + 1], start = w;
        qsort(g->adj + s, (size_t)(e - s), sizeof(int), cmp_int);
        for (int p = s; p < e; p++)
            if (w == start || g->adj[w - 1] != g->adj[p])
                g->adj[w++] = g->adj[p];
        g->off[i] = start;
    }
    g->off[n] = w;
    g->wt = malloc(sizeof(float) * (size_t)(w + 1));
    if (!g->wt) {
        rc = evs_fail(EVS_ERR_NOMEM, "synth", "out of memory for the neighbour graph");
        goto end;
    }
    for (int i = 0; i < n; i++)
        for (int p = g->off[i]; p < g->off[i + 1]; p++)
            g->wt[p] = (float)weight_of(
                sqdist(g->x + (size_t)i * g->dim, g->x + (size_t)g->adj[p] * g->dim, g->dim),
                g->beta);
end:
    free(edges);
    free(deg);
    free(fill);
    return rc;
}

/* ------------------------------------------------------------- cache */

/* The sparse graph of a large model takes seconds to build (all pairs of
 * frames), so it is kept in a cache file keyed by everything it depends on:
 * points, groups, k, beta and the pruning rule. A file that does not match
 * exactly is ignored and rebuilt. */
#define CACHE_MAGIC "EVSGEO01"

/* The cache folder is bounded: every model built adds a graph and a table,
 * so after a save the least recently used files go beyond this size. */
#define CACHE_MAX_BYTES ((size_t)1 << 30)

static void prune(const char *dir)
{
    static const char *const mine[] = {"geo-", "gtab-", NULL};
    int k = evs_cache_prune(dir, mine, CACHE_MAX_BYTES);
    if (k > 0)
        evs_verbose("synth: removed %d old cache files from %s (over %zu MB)\n", k, dir,
                    CACHE_MAX_BYTES >> 20);
}

static uint64_t fnv(uint64_t h, const void *p, size_t n)
{
    const unsigned char *b = p;
    for (size_t i = 0; i < n; i++)
        h = (h ^ b[i]) * 0x100000001b3ull;
    return h;
}

static uint64_t cache_key(const EvsGeoGraph *g)
{
    uint64_t h = 0xcbf29ce484222325ull;
    int hdr[4] = {g->n, g->dim, g->knn, g->gabriel};
    h = fnv(h, hdr, sizeof(hdr));
    h = fnv(h, &g->beta, sizeof(g->beta));
    h = fnv(h, g->x, sizeof(float) * (size_t)g->n * g->dim);
    if (g->group)
        h = fnv(h, g->group, sizeof(int) * (size_t)g->n);
    return h;
}

static void cache_name(const EvsGeoGraph *g, const char *dir, char *buf, size_t size)
{
    snprintf(buf, size, "%s/geo-%016llx.bin", dir, (unsigned long long)cache_key(g));
}

static int cache_load(EvsGeoGraph *g, const char *dir)
{
    char path[4096], magic[8];
    cache_name(g, dir, path, sizeof(path));
    FILE *f = fopen(path, "rb");
    int64_t ne = 0;
    uint64_t key = 0, sum = 0;
    int n = 0, ok = 0;
    if (!f)
        return -1;
    if (fread(magic, 1, 8, f) == 8 && !memcmp(magic, CACHE_MAGIC, 8) &&
        fread(&key, sizeof(key), 1, f) == 1 && key == cache_key(g) &&
        fread(&n, sizeof(n), 1, f) == 1 && n == g->n && fread(&ne, sizeof(ne), 1, f) == 1 &&
        ne >= 0 && ne < INT32_MAX && (g->off = malloc(sizeof(int) * ((size_t)n + 1))) &&
        (g->adj = malloc(sizeof(int) * (size_t)(ne + 1))) &&
        (g->wt = malloc(sizeof(float) * (size_t)(ne + 1))) &&
        fread(g->off, sizeof(int), (size_t)n + 1, f) == (size_t)n + 1 &&
        fread(g->adj, sizeof(int), (size_t)ne, f) == (size_t)ne &&
        fread(g->wt, sizeof(float), (size_t)ne, f) == (size_t)ne &&
        fread(&sum, sizeof(sum), 1, f) == 1) {
        uint64_t h = 0xcbf29ce484222325ull;
        h = fnv(h, g->off, sizeof(int) * ((size_t)n + 1));
        h = fnv(h, g->adj, sizeof(int) * (size_t)ne);
        h = fnv(h, g->wt, sizeof(float) * (size_t)ne);
        ok = h == sum && g->off[0] == 0 && g->off[n] == ne;
        for (int i = 0; ok && i < n; i++)
            ok = g->off[i] <= g->off[i + 1];
        for (int64_t e = 0; ok && e < ne; e++)
            ok = g->adj[e] >= 0 && g->adj[e] < n;
    }
    fclose(f);
    if (!ok) {
        free(g->off), free(g->adj), free(g->wt);
        g->off = g->adj = NULL, g->wt = NULL;
        return -1;
    }
    evs_verbose("synth: geodesic graph from cache %s\n", path);
    evs_cache_touch(path);
    return 0;
}

/* Failing to write the cache costs only time, so it never fails the run. */
static void cache_save(const EvsGeoGraph *g, const char *dir)
{
    char path[4096];
    EvsAtomic *a = NULL;
    mkdir(dir, 0777);
    cache_name(g, dir, path, sizeof(path));
    if (evs_atomic_new(&a, path, "synth") < 0) {
        evs_error_clear();
        return;
    }
    FILE *f = NULL;
    evs_atomic_file(a, &f, "wb");
    int64_t ne = g->off[g->n];
    uint64_t key = cache_key(g), h = 0xcbf29ce484222325ull;
    h = fnv(h, g->off, sizeof(int) * ((size_t)g->n + 1));
    h = fnv(h, g->adj, sizeof(int) * (size_t)ne);
    h = fnv(h, g->wt, sizeof(float) * (size_t)ne);
    int ok = f && fwrite(CACHE_MAGIC, 1, 8, f) == 8 && fwrite(&key, sizeof(key), 1, f) == 1 &&
             fwrite(&g->n, sizeof(int), 1, f) == 1 && fwrite(&ne, sizeof(ne), 1, f) == 1 &&
             fwrite(g->off, sizeof(int), (size_t)g->n + 1, f) == (size_t)g->n + 1 &&
             fwrite(g->adj, sizeof(int), (size_t)ne, f) == (size_t)ne &&
             fwrite(g->wt, sizeof(float), (size_t)ne, f) == (size_t)ne &&
             fwrite(&h, sizeof(h), 1, f) == 1;
    if (ok && evs_atomic_commit(&a) == 0)
        evs_verbose("synth: geodesic graph cached in %s\n", path);
    else
        evs_atomic_abort(&a);
    evs_error_clear();
    prune(dir);
}

/* ---------------------------------------------------------------- API */

int evs_geograph_new(EvsGeoGraph **out, const float *x, int dim, int n, int ld,
                     const EvsGeoOpts *opts)
{
    int rc = 0;
    EvsGeoGraph *g = NULL;
    *out = NULL;
    if (!x || dim <= 0 || n <= 0 || ld < dim)
        return evs_fail(EVS_ERR_INVAL, "synth", "geodesic graph: bad point array (%d x %d)", dim,
                        n);
    if (!(g = calloc(1, sizeof(*g))))
        return evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
    g->n = n;
    g->dim = dim;
    g->beta = opts && opts->beta > 0 ? opts->beta : 2.0;
    g->knn = opts && opts->knn > 0 ? opts->knn : 0;
    g->gabriel = opts && opts->gabriel && g->beta >= 2.0;
    if (opts && opts->group && g->knn) {
        if (!(g->group = malloc(sizeof(int) * n))) {
            rc = evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
            goto end;
        }
        for (int j = 0; j < n; j++) {
            if (opts->group[j] < 0) {
                rc = evs_fail(EVS_ERR_INVAL, "synth", "geodesic graph: negative group");
                goto end;
            }
            g->group[j] = opts->group[j];
            if (g->group[j] >= g->ngroups)
                g->ngroups = g->group[j] + 1;
        }
    }
    if (!(g->x = malloc(sizeof(float) * (size_t)dim * n))) {
        rc = evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
        goto end;
    }
    for (int j = 0; j < n; j++)
        memcpy(g->x + (size_t)j * dim, x + (size_t)j * ld, sizeof(float) * dim);
    if (g->knn && g->knn < n - 1) {
        if (!(opts->cache_dir && *opts->cache_dir && cache_load(g, opts->cache_dir) == 0)) {
            rc = build_knn(g);
            if (rc == 0 && opts->cache_dir && *opts->cache_dir)
                cache_save(g, opts->cache_dir);
        }
    } else {
        g->knn = 0;
        if (n <= DENSE_CACHE_MAX && (g->w = malloc(sizeof(float) * (size_t)n * n))) {
            for (int i = 0; i < n; i++)
                for (int j = 0; j <= i; j++) {
                    float v = (float)weight_of(
                        sqdist(g->x + (size_t)i * dim, g->x + (size_t)j * dim, dim), g->beta);
                    g->w[(size_t)i * n + j] = g->w[(size_t)j * n + i] = v;
                }
        }
    }
end:
    if (rc < 0)
        evs_geograph_free(&g);
    *out = g;
    return rc;
}

int evs_geograph_nodes(const EvsGeoGraph *self)
{
    return self->n;
}
int evs_geograph_dim(const EvsGeoGraph *self)
{
    return self->dim;
}
double evs_geograph_beta(const EvsGeoGraph *self)
{
    return self->beta;
}
const float *evs_geograph_point(const EvsGeoGraph *self, int k)
{
    return self->x + (size_t)k * self->dim;
}

int evs_geograph_neighbors(const EvsGeoGraph *self, int k, const int **adj, const float **w)
{
    if (!self->off) {
        *adj = NULL;
        *w = NULL;
        return 0;
    }
    *adj = self->adj + self->off[k];
    *w = self->wt + self->off[k];
    return self->off[k + 1] - self->off[k];
}

int64_t evs_geograph_edges(const EvsGeoGraph *self)
{
    return self->off ? self->off[self->n] : (int64_t)self->n * (self->n - 1);
}

size_t evs_geograph_bytes(const EvsGeoGraph *self)
{
    size_t b = sizeof(*self) + sizeof(float) * (size_t)self->dim * self->n;
    if (self->w)
        b += sizeof(float) * (size_t)self->n * self->n;
    if (self->off)
        b += sizeof(int) * ((size_t)self->n + 1) +
             (sizeof(int) + sizeof(float)) * self->off[self->n];
    return b;
}

double evs_geograph_euclid(const EvsGeoGraph *self, int k, int l)
{
    return sqrt(
        sqdist(self->x + (size_t)k * self->dim, self->x + (size_t)l * self->dim, self->dim));
}

/* Indexed binary min-heap on dist[]; pos[v] = slot of v or -1. */
typedef struct Heap {
    int *h, *pos, n;
    const double *key;
} Heap;

static void heap_up(Heap *q, int i)
{
    int v = q->h[i];
    while (i > 0) {
        int p = (i - 1) / 2;
        if (q->key[q->h[p]] <= q->key[v])
            break;
        q->h[i] = q->h[p];
        q->pos[q->h[i]] = i;
        i = p;
    }
    q->h[i] = v;
    q->pos[v] = i;
}

static void heap_down(Heap *q, int i)
{
    int v = q->h[i];
    for (;;) {
        int c = 2 * i + 1;
        if (c >= q->n)
            break;
        if (c + 1 < q->n && q->key[q->h[c + 1]] < q->key[q->h[c]])
            c++;
        if (q->key[q->h[c]] >= q->key[v])
            break;
        q->h[i] = q->h[c];
        q->pos[q->h[i]] = i;
        i = c;
    }
    q->h[i] = v;
    q->pos[v] = i;
}

static void heap_push_or_decrease(Heap *q, int v)
{
    if (q->pos[v] < 0) {
        q->h[q->n] = v;
        q->pos[v] = q->n++;
    }
    heap_up(q, q->pos[v]);
}

static int heap_pop(Heap *q)
{
    int v = q->h[0];
    q->pos[v] = -1;
    if (--q->n > 0) {
        q->h[0] = q->h[q->n];
        q->pos[q->h[0]] = 0;
        heap_down(q, 0);
    }
    return v;
}

int evs_geograph_dijkstra(const EvsGeoGraph *self, double *dist, int *pred, const int *src,
                          int nsrc, const int *targets, int ntargets)
{
    int rc = 0, n = self->n, remaining = 0;
    /* state: 0 unreached/open, 1 settled; want: 1 for a pending target */
    unsigned char *state = calloc((size_t)n, 1), *want = NULL;
    int *hbuf = NULL, *pos = NULL;
    if (!state)
        return evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
    if (nsrc <= 0) {
        rc = evs_fail(EVS_ERR_INVAL, "synth", "dijkstra: no source");
        goto end;
    }
    for (int i = 0; i < n; i++) {
        dist[i] = INFINITY;
        if (pred)
            pred[i] = -1;
    }
    for (int s = 0; s < nsrc; s++) {
        if (src[s] < 0 || src[s] >= n) {
            rc = evs_fail(EVS_ERR_INVAL, "synth", "dijkstra: source %d out of range", src[s]);
            goto end;
        }
        dist[src[s]] = 0;
    }
    if (targets && ntargets > 0) {
        if (!(want = calloc((size_t)n, 1))) {
            rc = evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
            goto end;
        }
        for (int t = 0; t < ntargets; t++)
            if (targets[t] >= 0 && targets[t] < n && !want[targets[t]])
                want[targets[t]] = 1, remaining++;
    }

    if (!self->off) {
        /* complete graph: the textbook O(n^2) array version is optimal here */
        for (int it = 0; it < n; it++) {
            int u = -1;
            double best = INFINITY;
            for (int v = 0; v < n; v++)
                if (!state[v] && dist[v] < best)
                    best = dist[v], u = v;
            if (u < 0)
                break;
            state[u] = 1;
            if (want && want[u] && --remaining == 0)
                break;
            const float *wu = self->w ? self->w + (size_t)u * n : NULL;
            const float *xu = self->x + (size_t)u * self->dim;
            for (int v = 0; v < n; v++) {
                if (state[v])
                    continue;
                double w = wu ? wu[v]
                              : weight_of(sqdist(xu, self->x + (size_t)v * self->dim, self->dim),
                                          self->beta);
                if (best + w < dist[v]) {
                    dist[v] = best + w;
                    if (pred)
                        pred[v] = u;
                }
            }
        }
    } else {
        Heap q = {
            .h = hbuf = malloc(sizeof(int) * n), .pos = pos = malloc(sizeof(int) * n), .key = dist};
        if (!hbuf || !pos) {
            rc = evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
            goto end;
        }
        for (int i = 0; i < n; i++)
            pos[i] = -1;
        for (int s = 0; s < nsrc; s++)
            if (pos[src[s]] < 0)
                heap_push_or_decrease(&q, src[s]);
        while (q.n > 0) {
            int u = heap_pop(&q);
            state[u] = 1;
            if (want && want[u] && --remaining == 0)
                break;
            double du = dist[u];
            for (int p = self->off[u]; p < self->off[u + 1]; p++) {
                int v = self->adj[p];
                if (state[v])
                    continue;
                double nd = du + self->wt[p];
                if (nd < dist[v]) {
                    dist[v] = nd;
                    if (pred)
                        pred[v] = u;
                    heap_push_or_decrease(&q, v);
                }
            }
        }
    }
end:
    free(state);
    free(want);
    free(hbuf);
    free(pos);
    return rc;
}

int evs_geograph_path(int *path, const int *pred, int n, int target)
{
    if (target < 0 || target >= n)
        return evs_fail(EVS_ERR_INVAL, "synth", "path: target %d out of range", target);
    int len = 1;
    for (int v = target; pred[v] >= 0; v = pred[v])
        if (++len > n)
            return evs_fail(EVS_ERR_INVAL, "synth", "path: predecessor loop");
    if (path) {
        int i = len - 1;
        for (int v = target; v >= 0; v = pred[v])
            path[i--] = v;
    }
    return len;
}

void evs_geograph_free(EvsGeoGraph **self)
{
    if (!self || !*self)
        return;
    free((*self)->x);
    free((*self)->group);
    free((*self)->w);
    free((*self)->off);
    free((*self)->adj);
    free((*self)->wt);
    free(*self);
    *self = NULL;
}

/* ------------------------------------------------------- distance table */

/* Unit selection (II-D) asks only for geodesics between units, about three
 * near-complete Dijkstra runs per phone. A table of all unit pairs turns
 * those into lookups; it costs one Dijkstra per unit once, on every core,
 * and is kept in the cache folder beside the graph. */
#define TABLE_MAGIC "EVSGTB02"
#define TABLE_HEADER 24 /* magic, key, m, pad: the doubles start aligned */

struct EvsGeoTable {
    int m, n;
    int *nodes;      /* m graph nodes */
    int *row;        /* n: row of a node, or -1 */
    double *d;       /* m x m, row i = distances from nodes[i] */
    const void *map; /* the cache file when d lives in it (mapped), else NULL */
    size_t map_len;
};

typedef struct TableJob {
    const EvsGeoGraph *g;
    EvsGeoTable *t;
    int first, step, rc;
    char msg[1024];
} TableJob;

static void *table_rows(void *arg)
{
    TableJob *j = arg;
    const EvsGeoGraph *g = j->g;
    EvsGeoTable *t = j->t;
    double *dist = malloc(sizeof(double) * g->n);
    if (!dist) {
        j->rc = EVS_ERR_NOMEM;
        snprintf(j->msg, sizeof(j->msg), "out of memory");
        return NULL;
    }
    for (int i = j->first; i < t->m && j->rc == 0; i += j->step) {
        /* stop once every unit is settled: the rest of the graph is not read */
        int rc = evs_geograph_dijkstra(g, dist, NULL, &t->nodes[i], 1, t->nodes, t->m);
        if (rc < 0) {
            const char *e = evs_error_message();
            snprintf(j->msg, sizeof(j->msg), "%s", e ? e : evs_strerror(rc));
            j->rc = rc;
            break;
        }
        for (int k = 0; k < t->m; k++)
            t->d[(size_t)i * t->m + k] = dist[t->nodes[k]];
    }
    free(dist);
    return NULL;
}

/* word-wise, so checking an 11 MB table costs about a millisecond */
static uint64_t hash64(uint64_t h, const void *p, size_t n)
{
    const unsigned char *b = p;
    size_t i = 0;
    for (; i + 8 <= n; i += 8) {
        uint64_t w;
        memcpy(&w, b + i, 8);
        h = (h ^ w) * 0x9e3779b97f4a7c15ull;
        h ^= h >> 29;
    }
    for (; i < n; i++)
        h = (h ^ b[i]) * 0x100000001b3ull;
    return h;
}

static uint64_t table_key(const EvsGeoGraph *g, const int *nodes, int m)
{
    uint64_t h = cache_key(g);
    int hdr[2] = {m, g->off ? 1 : 0};
    h = fnv(h, hdr, sizeof(hdr));
    return hash64(h, nodes, sizeof(int) * (size_t)m);
}

/* The file is mapped rather than read (evs_file_map): the set-up of a
 * 60-clip model went from 0.10 to 0.04 s. */
static int table_load(EvsGeoTable *t, const char *path, uint64_t key)
{
    const void *map;
    size_t cells = (size_t)t->m * t->m, len = TABLE_HEADER + sizeof(double) * cells + 8, got;
    if (evs_file_map(&map, &got, path) < 0)
        return -1;
    const unsigned char *b = map;
    uint64_t k = 0, sum = 0;
    int m = 0;
    if (got == len) {
        memcpy(&k, b + 8, 8);
        memcpy(&m, b + 16, 4);
        memcpy(&sum, b + len - 8, 8);
    }
    if (got != len || memcmp(b, TABLE_MAGIC, 8) || k != key || m != t->m ||
        hash64(key, b + TABLE_HEADER, sizeof(double) * cells) != sum) {
        evs_file_unmap(map, got);
        return -1;
    }
    free(t->d);
    t->d = (double *)(void *)(b + TABLE_HEADER);
    t->map = map, t->map_len = len;
    evs_verbose("synth: unit distance table from cache %s\n", path);
    evs_cache_touch(path);
    return 0;
}

static void table_save(const EvsGeoTable *t, const char *dir, const char *path, uint64_t key)
{
    EvsAtomic *a = NULL;
    mkdir(dir, 0777);
    if (evs_atomic_new(&a, path, "synth") < 0) {
        evs_error_clear();
        return;
    }
    FILE *f = NULL;
    evs_atomic_file(a, &f, "wb");
    size_t cells = (size_t)t->m * t->m;
    uint64_t sum = hash64(key, t->d, sizeof(double) * cells);
    int pad = 0;
    int ok = f && fwrite(TABLE_MAGIC, 1, 8, f) == 8 && fwrite(&key, sizeof(key), 1, f) == 1 &&
             fwrite(&t->m, sizeof(int), 1, f) == 1 && fwrite(&pad, sizeof(int), 1, f) == 1 &&
             fwrite(t->d, sizeof(double), cells, f) == cells &&
             fwrite(&sum, sizeof(sum), 1, f) == 1;
    if (ok && evs_atomic_commit(&a) == 0)
        evs_verbose("synth: unit distance table cached in %s\n", path);
    else
        evs_atomic_abort(&a);
    evs_error_clear();
    prune(dir);
}

int evs_geotable_new(EvsGeoTable **out, const EvsGeoGraph *g, const int *nodes, int m, int threads,
                     const char *cache_dir)
{
    int rc = 0;
    EvsGeoTable *t = calloc(1, sizeof(*t));
    *out = NULL;
    if (!t)
        return evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
    t->m = m, t->n = g->n;
    if (m <= 0 || !nodes) {
        rc = evs_fail(EVS_ERR_INVAL, "synth", "distance table: no nodes");
        goto end;
    }
    if (!(t->nodes = malloc(sizeof(int) * m)) || !(t->row = malloc(sizeof(int) * g->n))) {
        rc = evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
        goto end;
    }
    for (int i = 0; i < g->n; i++)
        t->row[i] = -1;
    for (int i = 0; i < m; i++) {
        if (nodes[i] < 0 || nodes[i] >= g->n || t->row[nodes[i]] >= 0) {
            rc = evs_fail(EVS_ERR_INVAL, "synth",
                          "distance table: node %d repeated or out of range", nodes[i]);
            goto end;
        }
        t->nodes[i] = nodes[i];
        t->row[nodes[i]] = i;
    }
    uint64_t key = table_key(g, t->nodes, m);
    char path[4096] = "";
    if (cache_dir && *cache_dir) {
        snprintf(path, sizeof(path), "%s/gtab-%016llx.bin", cache_dir, (unsigned long long)key);
        if (table_load(t, path, key) == 0)
            goto end;
    }
    if (!(t->d = malloc(sizeof(double) * (size_t)m * m))) {
        rc = evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
        goto end;
    }
    if (threads < 1)
        threads = 1;
    if (threads > 16)
        threads = 16;
    TableJob job[16];
    pthread_t th[16];
    int started = 0;
    for (int k = 0; k < threads; k++) {
        job[k] = (TableJob){.g = g, .t = t, .first = k, .step = threads};
        if (k > 0 && pthread_create(&th[k], NULL, table_rows, &job[k]) == 0)
            started |= 1 << k;
    }
    /* rows of a worker that could not start are done here */
    for (int k = 0; k < threads; k++)
        if (!(started & (1 << k)))
            table_rows(&job[k]);
    for (int k = 1; k < threads; k++)
        if (started & (1 << k))
            pthread_join(th[k], NULL);
    for (int k = 0; k < threads; k++)
        if (job[k].rc < 0) {
            rc = evs_fail(job[k].rc, "synth", "%s", job[k].msg);
            goto end;
        }
    if (path[0])
        table_save(t, cache_dir, path, key);
end:
    if (rc < 0)
        evs_geotable_free(&t);
    *out = t;
    return rc;
}

int evs_geotable_row(const EvsGeoTable *self, int node)
{
    return self && node >= 0 && node < self->n ? self->row[node] : -1;
}

const double *evs_geotable_dist(const EvsGeoTable *self, int row)
{
    return self->d + (size_t)row * self->m;
}

int evs_geotable_size(const EvsGeoTable *self)
{
    return self ? self->m : 0;
}

void evs_geotable_free(EvsGeoTable **self)
{
    if (!self || !*self)
        return;
    free((*self)->nodes);
    free((*self)->row);
    if ((*self)->map)
        evs_file_unmap((*self)->map, (*self)->map_len);
    else
        free((*self)->d);
    free(*self);
    *self = NULL;
}
