/* example_write_line for a hosted C library. */
#include "example_io.h"

#include <stdio.h>

void example_write_line(const char *line)
{
    fputs(line, stdout);
    fputc('\n', stdout);
}
