/* example_write_line and example_write_warning for a hosted C library. */
#include "example_io.h"

#include <stdio.h>

void example_write_line(const char *line)
{
    fputs(line, stdout);
    fputc('\n', stdout);
}

void example_write_warning(const char *line)
{
    fputs("warning: ", stderr);
    fputs(line, stderr);
    fputc('\n', stderr);
}
