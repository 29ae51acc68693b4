/* ARM semihosting: the debugger (here QEMU) does the I/O for the target. */
#ifndef SEMIHOST_H
#define SEMIHOST_H

void semihost_write0(const char *s);
/* End the run with an exit status (QEMU's own exit status). */
void semihost_exit(int status) __attribute__((noreturn));

#endif /* SEMIHOST_H */
