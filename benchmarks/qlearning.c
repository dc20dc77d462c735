/* Tabular epsilon-greedy Q-learning with random tie-breaking, written as plainly as C allows: the reference loop
 * benchmarks/end_to_end.py compares `mwurl run` with. The same algorithm as mwurl's kernel (xoshiro256**, outcome
 * drawn by running sums, ties broken uniformly at random, no bootstrap from a terminal state); the model is read from
 * a file mwurl writes. Usage: qlearning MODEL EPISODES ALPHA GAMMA EPSILON MAX_STEPS; prints steps and seconds.
 */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

static uint64_t s[4] = {0x9E3779B97F4A7C15ull, 0xBF58476D1CE4E5B9ull, 0x94D049BB133111EBull, 0x2545F4914F6CDD1Dull};

static inline uint64_t rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

static inline uint64_t next(void) {
    uint64_t result = rotl(s[1] * 5, 7) * 9, t = s[1] << 17;
    s[2] ^= s[0]; s[3] ^= s[1]; s[1] ^= s[2]; s[0] ^= s[3]; s[2] ^= t; s[3] = rotl(s[3], 45);
    return result;
}

static inline double uniform(void) { return (double)(next() >> 11) * (1.0 / 9007199254740992.0); }

int main(int argc, char **argv) {
    if (argc != 7) { fprintf(stderr, "usage: qlearning MODEL EPISODES ALPHA GAMMA EPSILON MAX_STEPS\n"); return 2; }
    FILE *f = fopen(argv[1], "rb");
    if (!f) { perror(argv[1]); return 2; }
    int64_t dims[4];  /* states, actions, outcomes, start */
    if (fread(dims, sizeof dims, 1, f) != 1) return 2;
    int64_t S = dims[0], A = dims[1], K = dims[2], start = dims[3], n = S * A * K;
    int64_t *next_state = malloc(n * sizeof *next_state);
    double *prob = malloc(n * sizeof *prob), *reward = malloc(n * sizeof *reward), *q = calloc(S * A, sizeof *q);
    uint8_t *terminal = malloc(S);
    if (fread(next_state, sizeof *next_state, n, f) != (size_t)n || fread(prob, sizeof *prob, n, f) != (size_t)n ||
        fread(reward, sizeof *reward, n, f) != (size_t)n || fread(terminal, 1, S, f) != (size_t)S) return 2;
    fclose(f);
    long episodes = atol(argv[2]);
    double alpha = atof(argv[3]), gamma = atof(argv[4]), eps = atof(argv[5]);
    long max_steps = atol(argv[6]), steps = 0;
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (long e = 0; e < episodes; e++) {
        int64_t st = start;
        for (long t = 0; t < max_steps; t++) {
            int64_t a;
            if (uniform() < eps) {
                a = (int64_t)(uniform() * A);
            } else {  /* argmax with ties broken uniformly at random */
                double best = q[st * A];
                int64_t ties = 1;
                a = 0;
                for (int64_t b = 1; b < A; b++) {
                    double v = q[st * A + b];
                    if (v > best) { best = v; a = b; ties = 1; }
                    else if (v == best && (int64_t)(uniform() * ++ties) == 0) a = b;
                }
            }
            double u = uniform(), acc = 0.0;
            int64_t j = 0, base = (st * A + a) * K;
            for (int64_t k = 0; k < K - 1; k++) { acc += prob[base + k]; j += acc <= u; }
            while (prob[base + j] == 0.0 && j > 0) j--;
            int64_t s2 = next_state[base + j];
            double target = reward[base + j];
            if (!terminal[s2]) {
                double m = q[s2 * A];
                for (int64_t b = 1; b < A; b++) if (q[s2 * A + b] > m) m = q[s2 * A + b];
                target += gamma * m;
            }
            q[st * A + a] += alpha * (target - q[st * A + a]);
            st = s2;
            steps++;
            if (terminal[st]) break;
        }
    }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    printf("%ld %.6f\n", steps, (t1.tv_sec - t0.tv_sec) + 1e-9 * (t1.tv_nsec - t0.tv_nsec));
    return 0;
}
