/*
 * cpf_board_semihost.c - cpf_board_io.h through ARM semihosting (bkpt 0xAB on
 * M-profile cores): SYS_WRITE0 and SYS_EXIT.
 */
#include "cpf_board_io.h"

#define CPF_SYS_WRITE0 0x04
#define CPF_SYS_EXIT 0x18
#define CPF_ADP_STOPPED_APPLICATION_EXIT 0x20026
#define CPF_ADP_STOPPED_RUN_TIME_ERROR 0x20023

static void cpf_board_semihost(int operation, const void *argument) {
  register int r0 __asm__("r0") = operation;
  register const void *r1 __asm__("r1") = argument;
  __asm__ volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
}

void cpf_board_write(const char *text) {
  cpf_board_semihost(CPF_SYS_WRITE0, text);
}

void cpf_board_exit(int status) {
  /* On 32-bit ARM the argument of SYS_EXIT is the reason code itself: the host
     exits 0 for an application exit and non-zero for a run-time error. */
  cpf_board_semihost(CPF_SYS_EXIT, (const void *)(status == 0
      ? CPF_ADP_STOPPED_APPLICATION_EXIT : CPF_ADP_STOPPED_RUN_TIME_ERROR));
  for (;;) {
  }
}
