/* Line formatting for the examples (see example_io.h). */
#include "example_io.h"

#include <string.h>

char *example_put_str(char *end, const char *s)
{
    size_t n = strlen(s);
    memcpy(end, s, n + 1);
    return end + n;
}

char *example_put_u32(char *end, uint32_t v)
{
    char tmp[10];
    int n = 0;
    do {
        tmp[n++] = (char)('0' + v % 10u);
        v /= 10u;
    } while (v != 0u);
    while (n > 0) *end++ = tmp[--n];
    *end = '\0';
    return end;
}

char *example_put_i32(char *end, int32_t v)
{
    if (v < 0) {
        *end++ = '-';
        /* -(v + 1) + 1 keeps INT32_MIN in range. */
        return example_put_u32(end, (uint32_t)(-(v + 1)) + 1u);
    }
    return example_put_u32(end, (uint32_t)v);
}

char *example_put_hex64(char *end, double x)
{
    static const char digits[] = "0123456789abcdef";
    uint64_t bits;
    int i;
    memcpy(&bits, &x, sizeof bits);
    for (i = 15; i >= 0; --i) *end++ = digits[(bits >> (4 * i)) & 0xFu];
    *end = '\0';
    return end;
}

char *example_put_milli(char *end, double x)
{
    /* Values beyond +-2^31/1000 are not expected from a controller; clamp so
     * the conversion below is defined. */
    double m = x * 1000.0;
    if (m > 2147483647.0) m = 2147483647.0;
    if (m < -2147483647.0) m = -2147483647.0;
    return example_put_i32(end, (int32_t)m);
}
