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
 * The most stack [bytes] used since reset, from the top of the stack down to the
 * deepest word written (the reset handler fills the reserved stack with a
 * pattern); -1 where it is not measured.
 */
long cpf_board_stack_used(void);

/**
 * Called just before and just after each timed call of cpf_controller(): an
 * instruction trace counts what runs between them (make icount).
 */
void cpf_board_begin(void);
void cpf_board_end(void);

#endif /* CPF_BOARD_IO_H */
