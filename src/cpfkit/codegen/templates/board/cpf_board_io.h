/*
 * cpf_board_io.h - what the check harness needs of the board: text output, exit
 * with a status, and two markers around a controller call.
 *
 * On the board these are ARM semihosting calls (cpf_board_semihost.c): the
 * debugger or emulator (qemu-system-arm -semihosting-config enable=on) prints
 * the text and ends the run with the status.
 */
#ifndef CPF_BOARD_IO_H
#define CPF_BOARD_IO_H

/** Write a NUL-terminated string to the host's console. */
void cpf_board_write(const char *text);

/** End the program: status 0 is success, any other value failure. Never returns. */
void cpf_board_exit(int status);

/**
 * Called just before and just after each timed call of cpf_controller(): an
 * instruction trace counts what runs between them (make icount), and
 * cpf_board_begin() notes the caller's stack pointer for cpf_board_call_stack().
 */
void cpf_board_begin(void);
void cpf_board_end(void);

/**
 * Stack [bytes], found by the pattern the reset handler fills the reserved stack
 * with: the most used since reset (cpf_board_stack_used), the most used below the
 * stack pointer of cpf_board_begin()'s caller, i.e. by the timed calls
 * (cpf_board_call_stack), and the size reserved (cpf_board_stack_reserved).
 * Each is -1 where it is not measured.
 */
long cpf_board_stack_used(void);
long cpf_board_call_stack(void);
long cpf_board_stack_reserved(void);

#endif /* CPF_BOARD_IO_H */
