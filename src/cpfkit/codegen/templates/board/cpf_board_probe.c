/*
 * cpf_board_probe.c - the markers around the timed calls, and the stack they use.
 *
 * The reset handler fills the reserved stack, cpf_board_stack_bottom up to its
 * own stack pointer, with CPF_BOARD_STACK_FILL; the deepest word that no longer
 * holds it is the deepest the stack has gone.
 */
#include <stdint.h>

#include "cpf_board.h"
#include "cpf_board_io.h"

extern uint32_t cpf_board_stack_bottom[], cpf_board_stack_top[];

static const uint32_t *cpf_board_call_sp;

__attribute__((noinline)) void cpf_board_begin(void) {
  const uint32_t *sp;
  __asm__ volatile("mov %0, sp" : "=r"(sp)::"memory");
  cpf_board_call_sp = sp;
}

__attribute__((noinline)) void cpf_board_end(void) {
  __asm__ volatile("" ::: "memory");
}

static const uint32_t *cpf_board_deepest(void) {
  const uint32_t *at = cpf_board_stack_bottom;
  while (at < cpf_board_stack_top && *at == CPF_BOARD_STACK_FILL) ++at;
  return at;
}

long cpf_board_stack_used(void) {
  return (long)((const char *)cpf_board_stack_top - (const char *)cpf_board_deepest());
}

long cpf_board_call_stack(void) {
  if (!cpf_board_call_sp) return -1;
  return (long)((const char *)cpf_board_call_sp - (const char *)cpf_board_deepest());
}

long cpf_board_stack_reserved(void) {
  return (long)((const char *)cpf_board_stack_top - (const char *)cpf_board_stack_bottom);
}
