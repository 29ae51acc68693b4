/* errno around one call of fivebar_dependent_angles, for any version of the
 * five-bar library that has it (the same signature since the first one), so
 * the errno check can be run against a library from before the fix.
 *
 *   errno_probe MODE Q1 Q2 P0 .. P(FIVEBAR_NP-1)
 * prints "status errno". */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>

#include "fivebar.h"

int main(int argc, char **argv)
{
    double p[FIVEBAR_NP], q[2], out[2];
    int i, mode, st, err;
    if (argc != 4 + FIVEBAR_NP) {
        fprintf(stderr, "usage: %s MODE Q1 Q2 P0 .. P%d\n", argv[0], FIVEBAR_NP - 1);
        return 2;
    }
    mode = atoi(argv[1]);
    q[0] = strtod(argv[2], NULL);
    q[1] = strtod(argv[3], NULL);
    for (i = 0; i < FIVEBAR_NP; ++i) p[i] = strtod(argv[4 + i], NULL);
    errno = 0;
    st = fivebar_dependent_angles(p, mode, q, out);
    err = errno;
    printf("%d %d\n", st, err);
    return 0;
}
