/*
 * Output for the examples, the same on a workstation and on a bare-metal
 * target: one line at a time, no printf.  newlib's printf of a double goes
 * through dtoa, which allocates; the examples print doubles as the hex of
 * their bits instead, which is also exact, so a run on the target can be
 * compared with a run on the workstation bit for bit.
 *
 * The platform supplies example_write_line (example_io_host.c here,
 * embedded/semihost.c on the Cortex-M4).
 */
#ifndef EXAMPLE_IO_H
#define EXAMPLE_IO_H

#include <stdint.h>

/* Write one NUL-terminated line; the platform adds the newline. */
void example_write_line(const char *line);
/* The same for a warning: on a host to stderr, prefixed "warning: " (the
 * target has one channel and writes it there, with the same prefix). */
void example_write_warning(const char *line);

/* Appenders into a line buffer; each returns the new end (NUL-terminated).
 * The caller sizes the buffer: hex64 writes 16 characters, u32/i32 up to 11,
 * milli up to 24. */
char *example_put_str(char *end, const char *s);
char *example_put_u32(char *end, uint32_t v);
char *example_put_i32(char *end, int32_t v);
char *example_put_hex64(char *end, double x);
/* x in thousandths, rounded toward zero (for people; the hex is exact). */
char *example_put_milli(char *end, double x);

#endif /* EXAMPLE_IO_H */
