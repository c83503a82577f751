/* Grid A* over a 3-D occupancy grid, 26-connected, Euclidean step costs.

   Compiled by bench/harness/grid_search.py with the system C compiler and called
   through ctypes.  Cells are indexed i + nx * (j + ny * k); `blocked[c]` != 0 marks a
   cell the path may not enter.  The heuristic is the Euclidean distance to the goal
   cell's centre (admissible for 26-connected moves with Euclidean costs), so the path
   returned is a shortest one on the grid graph.  The open list is a binary heap with a
   position index (decrease-key), so memory stays linear in the cells.

   Returns the number of cells written to `path` (start first), -1 when the goal is not
   reachable, -2 when `capacity` is too small, -3 when memory runs out. */
#include <math.h>
#include <stdlib.h>

typedef struct {
    int *cells;      /* heap of cell indices */
    int *where;      /* position of each cell in the heap, -1 if absent */
    double *f;       /* priority of each cell */
    int size;
} Heap;

static void swap_at(Heap *h, int a, int b) {
    int ca = h->cells[a], cb = h->cells[b];
    h->cells[a] = cb;
    h->cells[b] = ca;
    h->where[cb] = a;
    h->where[ca] = b;
}

static void sift_up(Heap *h, int i) {
    while (i > 0) {
        int parent = (i - 1) / 2;
        if (h->f[h->cells[parent]] <= h->f[h->cells[i]]) break;
        swap_at(h, i, parent);
        i = parent;
    }
}

static void sift_down(Heap *h, int i) {
    for (;;) {
        int l = 2 * i + 1, r = l + 1, best = i;
        if (l < h->size && h->f[h->cells[l]] < h->f[h->cells[best]]) best = l;
        if (r < h->size && h->f[h->cells[r]] < h->f[h->cells[best]]) best = r;
        if (best == i) return;
        swap_at(h, i, best);
        i = best;
    }
}

static void push_or_decrease(Heap *h, int cell, double f) {
    h->f[cell] = f;
    if (h->where[cell] < 0) {
        h->cells[h->size] = cell;
        h->where[cell] = h->size;
        h->size++;
    }
    sift_up(h, h->where[cell]);
}

static int pop(Heap *h) {
    int top = h->cells[0];
    h->size--;
    if (h->size > 0) {
        h->cells[0] = h->cells[h->size];
        h->where[h->cells[0]] = 0;
        sift_down(h, 0);
    }
    h->where[top] = -1;
    return top;
}

int grid_astar(const unsigned char *blocked, int nx, int ny, int nz, double hx, double hy,
               double hz, int start, int goal, int *path, int capacity) {
    long n = (long)nx * ny * nz;
    double *g = malloc(sizeof(double) * n);
    int *parent = malloc(sizeof(int) * n);
    unsigned char *closed = calloc((size_t)n, 1);
    Heap heap = {malloc(sizeof(int) * n), malloc(sizeof(int) * n), malloc(sizeof(double) * n), 0};
    int result = -1;
    if (!g || !parent || !closed || !heap.cells || !heap.where || !heap.f) {
        result = -3;
        goto done;
    }
    for (long c = 0; c < n; ++c) {
        g[c] = INFINITY;
        heap.where[c] = -1;
    }
    int gi = goal % nx, gj = (goal / nx) % ny, gk = goal / (nx * ny);
    g[start] = 0.0;
    parent[start] = -1;
    push_or_decrease(&heap, start, 0.0);
    while (heap.size > 0) {
        int c = pop(&heap);
        if (c == goal) break;
        closed[c] = 1;
        int ci = c % nx, cj = (c / nx) % ny, ck = c / (nx * ny);
        for (int dk = -1; dk <= 1; ++dk)
            for (int dj = -1; dj <= 1; ++dj)
                for (int di = -1; di <= 1; ++di) {
                    int i = ci + di, j = cj + dj, k = ck + dk;
                    if ((di | dj | dk) == 0 || i < 0 || j < 0 || k < 0 || i >= nx || j >= ny ||
                        k >= nz)
                        continue;
                    int m = i + nx * (j + ny * k);
                    if (blocked[m] || closed[m]) continue;
                    double step = sqrt(di * di * hx * hx + dj * dj * hy * hy + dk * dk * hz * hz);
                    double cost = g[c] + step;
                    if (cost >= g[m]) continue;
                    g[m] = cost;
                    parent[m] = c;
                    double ex = (gi - i) * hx, ey = (gj - j) * hy, ez = (gk - k) * hz;
                    push_or_decrease(&heap, m, cost + sqrt(ex * ex + ey * ey + ez * ez));
                }
    }
    if (isinf(g[goal])) goto done;
    int count = 0;
    for (int c = goal; c >= 0; c = parent[c]) count++;
    if (count > capacity) {
        result = -2;
        goto done;
    }
    int at = count - 1;
    for (int c = goal; c >= 0; c = parent[c]) path[at--] = c;
    result = count;
done:
    free(g);
    free(parent);
    free(closed);
    free(heap.cells);
    free(heap.where);
    free(heap.f);
    return result;
}
