/*
 * The measurement firmware's table of calls, one entry per exported function
 * of every library in the build.  gen_calls.py writes the table from the
 * libraries' *_meta.json, so a function added to the library is measured
 * without editing anything here.
 */
#ifndef BENCH_H
#define BENCH_H

typedef int (*bench_call)(void);

typedef struct {
    const char *name;    /* the exported function */
    bench_call valid;    /* a call at a valid state (Table 1, mode +1) */
    bench_call unclosed; /* a call where the loop cannot close, or NULL
                            when the function takes no configuration */
} bench_entry;

/* Sets up the models the bounded-stack forms take; non-zero on failure. */
int bench_setup(void);

extern const bench_entry bench_entries[];
extern const int bench_count;
/* FIVEBAR_ERR_NOT_ASSEMBLED of the library (from the meta's status table). */
extern const int bench_not_assembled;

#endif /* BENCH_H */
