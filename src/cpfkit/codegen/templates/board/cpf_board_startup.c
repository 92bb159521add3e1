/*
 * cpf_board_startup.c - vector table and reset handler of the firmware.
 *
 * The reset handler enables the FPU (CP10 and CP11 in CPACR, then DSB and ISB)
 * before anything else, and is built without floating-point registers
 * (general-regs-only), so that no float instruction can run before the FPU is on.
 * It then copies .data from its load address, zeroes .bss, fills the reserved
 * stack with a pattern (for cpf_board_stack_used()) and calls main(); the status
 * main() returns ends the program. Every other exception and interrupt
 * goes to cpf_board_fault(), which reports the fault status registers and ends
 * the program with a failure: a fault never hangs a test. board.mk builds this
 * file with -fno-tree-loop-distribute-patterns, so that the loops stay loops and
 * call no library function.
 */
#include <stdint.h>

#include "cpf_board.h"
#include "cpf_board_io.h"

/* Symbols of the linker script cpf_board.ld. */
extern uint32_t cpf_board_data_load[], cpf_board_data_start[], cpf_board_data_end[];
extern uint32_t cpf_board_bss_start[], cpf_board_bss_end[];
extern uint32_t cpf_board_stack_bottom[], cpf_board_stack_top[];

/* Words left unfilled below the reset handler's stack pointer. */
#define CPF_BOARD_STACK_SPARE 64

int main(void);
void cpf_board_reset(void);
void cpf_board_fault(void);

typedef void (*cpf_board_handler)(void);

/** The initial stack pointer, then the handlers of the exceptions 1.. (reset first). */
typedef struct {
  uint32_t *stack;
  cpf_board_handler handlers[CPF_BOARD_HANDLER_COUNT];
} cpf_board_vector_table;

__attribute__((section(".cpf_vectors"), used))
const cpf_board_vector_table cpf_board_vectors = {
  cpf_board_stack_top,
  {CPF_BOARD_HANDLERS(cpf_board_reset, cpf_board_fault)}
};

#define CPF_REGISTER(address) (*(volatile uint32_t *)(address))
#define CPF_CPACR CPF_REGISTER(0xE000ED88u)
#define CPF_CFSR CPF_REGISTER(0xE000ED28u)
#define CPF_HFSR CPF_REGISTER(0xE000ED2Cu)

__attribute__((noreturn, target("general-regs-only")))
void cpf_board_reset(void) {
  uint32_t *from, *to;
#if CPF_BOARD_FPU
  CPF_CPACR |= 0xFu << 20; /* CP10, CP11: full access */
  __asm__ volatile("dsb\n\tisb" ::: "memory");
#endif
  for (from = cpf_board_data_load, to = cpf_board_data_start; to < cpf_board_data_end;) {
    *to++ = *from++;
  }
  for (to = cpf_board_bss_start; to < cpf_board_bss_end;) *to++ = 0;
  __asm__ volatile("mov %0, sp" : "=r"(from));
  for (to = cpf_board_stack_bottom; to < from - CPF_BOARD_STACK_SPARE;) {
    *to++ = CPF_BOARD_STACK_FILL;
  }
  cpf_board_exit(main());
  for (;;) {
  }
}

static void cpf_board_hex(char *out, uint32_t value) {
  static const char digits[] = "0123456789abcdef";
  int k;
  for (k = 0; k < 8; ++k) out[k] = digits[(value >> (28 - 4 * k)) & 0xFu];
  out[8] = '\0';
}

__attribute__((noreturn, target("general-regs-only")))
void cpf_board_fault(void) {
  char hex[9];
  cpf_board_write("FAIL: fault exception (CFSR 0x");
  cpf_board_hex(hex, CPF_CFSR);
  cpf_board_write(hex);
  cpf_board_write(", HFSR 0x");
  cpf_board_hex(hex, CPF_HFSR);
  cpf_board_write(hex);
  cpf_board_write(")\n");
  cpf_board_exit(1);
  for (;;) {
  }
}
