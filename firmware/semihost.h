/* Arm semihosting (bkpt 0xAB) for the self-test image: the host (QEMU with
 * -semihosting-config enable=on) prints the text and takes the exit code. */
#ifndef FIRMWARE_SEMIHOST_H
#define FIRMWARE_SEMIHOST_H

void semihost_write(const char *text);
void semihost_write_int(long value);
void semihost_exit(int status) __attribute__((noreturn));

#endif
