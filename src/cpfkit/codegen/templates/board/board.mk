# board/board.mk - the self-checking firmware of the controller for @BOARD@
# (@SUMMARY@), included by ../Makefile. From the package's folder:
#   make board    build board/build/cpf_board_check.elf and print its sizes
#   make qemu     build it and run it under qemu-system-arm -M @QEMU_MACHINE@; its
#                 output (semihosting) goes to stdout, and the status is the check's:
#                 0 PASS, 1 FAIL (make then fails)
#   make icount   run it under QEMU's instruction trace and print the instructions
#                 per cpf_controller() call (QEMU counts instructions: it is not
#                 cycle-accurate, and a real core also waits on memory and the FPU)
#   make board-clean  remove board/build (make clean does too)
# Needs the Debian packages gcc-arm-none-eabi and libnewlib-arm-none-eabi (board),
# and qemu-system-arm (qemu, icount). Override ARM_CC, ARM_SIZE and QEMU for other
# installations; a QEMU run is stopped after QEMU_TIMEOUT seconds.
ARM_CC ?= arm-none-eabi-gcc
ARM_SIZE ?= arm-none-eabi-size
QEMU ?= qemu-system-arm
QEMU_TIMEOUT ?= 600
BOARD_CPU = @CPU_FLAGS@
BOARD_CFLAGS ?= -std=c99 -O2 -Wall -Wextra -Werror -pedantic@WARNINGS@
# -fstack-usage: each object's functions' own stack, in board/build/*.su.
BOARD_OBJ_FLAGS = -ffunction-sections -fdata-sections -fstack-usage -I. -Iboard
BOARD_LDFLAGS = -nostartfiles -T board/cpf_board.ld -Wl,--gc-sections \
  -Wl,-Map=$(BOARD_BUILD)/cpf_board_check.map --specs=nano.specs --specs=nosys.specs
BOARD_BUILD = board/build
FIRMWARE = $(BOARD_BUILD)/cpf_board_check.elf
LIBRARY_OBJ = $(BOARD_BUILD)/cpf_gen.o $(BOARD_BUILD)/cpf.o
HARNESS_OBJ = $(BOARD_BUILD)/cpf_board_startup.o $(BOARD_BUILD)/cpf_board_semihost.o \
  $(BOARD_BUILD)/cpf_board_probe.o $(BOARD_BUILD)/cpf_board_check.o \
  $(BOARD_BUILD)/cpf_check_data.o
QEMU_RUN = timeout $(QEMU_TIMEOUT) $(QEMU) -M @QEMU_MACHINE@ -nographic -monitor none \
  -serial none -chardev stdio,id=cpf_console -semihosting-config enable=on,target=native,chardev=cpf_console \
  -kernel $(FIRMWARE)
ARM_PACKAGES = the Debian packages gcc-arm-none-eabi and libnewlib-arm-none-eabi \
  (apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi)

board: $(FIRMWARE) board-size

qemu: board-qemu-tool $(FIRMWARE)
	@$(QEMU_RUN)

# One instruction per translation block (-singlestep before QEMU 8.1, removed in 9.0),
# and each block's execution logged to the pipe on file descriptor 3; the firmware's
# own output goes to board/build/icount.out, and a FAIL there fails the target.
icount: board-qemu-tool $(FIRMWARE)
	@one=$$($(QEMU) --version | awk 'NR == 1 { split($$4, v, "."); \
	  print (v[1] > 8 || (v[1] == 8 && v[2] >= 1)) ? "-accel tcg,one-insn-per-tb=on" \
	  : "-singlestep" }'); \
	{ $(QEMU_RUN) $$one -d exec,nochain -D /dev/fd/3 3>&1 >$(BOARD_BUILD)/icount.out \
	  | awk -f board/cpf_board_icount.awk; } && \
	{ tail -n 1 $(BOARD_BUILD)/icount.out | grep -qx PASS || { echo "make icount: the" \
	  "firmware's check did not pass (board/build/icount.out):" >&2; \
	  cat $(BOARD_BUILD)/icount.out >&2; exit 1; }; }

$(FIRMWARE): $(LIBRARY_OBJ) $(HARNESS_OBJ) board/cpf_board.ld
	$(ARM_CC) $(BOARD_CPU) $(BOARD_CFLAGS) $(BOARD_LDFLAGS) -o $@ $(HARNESS_OBJ) \
	  $(LIBRARY_OBJ) -lm

# The library's sources are in the package's folder, the harness's in board/.
vpath %.c board
$(BOARD_BUILD)/%.o: %.c | board-arm-tools
	@mkdir -p $(BOARD_BUILD)
	$(ARM_CC) $(BOARD_CPU) $(BOARD_CFLAGS) $(BOARD_OBJ_FLAGS) -c -o $@ $<

# The reset handler's loops must stay loops: no call to memcpy or memset before main.
$(BOARD_BUILD)/cpf_board_startup.o: BOARD_OBJ_FLAGS += -fno-tree-loop-distribute-patterns

$(BOARD_BUILD)/cpf_gen.o: cpf_gen.c cpf_gen.h
$(BOARD_BUILD)/cpf.o: cpf.c cpf.h cpf_config.h cpf_gen.h
$(HARNESS_OBJ): board/cpf_board.h board/cpf_board_io.h board/cpf_check_data.h cpf.h \
  cpf_config.h

# Sizes: the library objects whole (every function of cpf_gen.c and cpf.c), the
# firmware, and the firmware's code and constants by origin (cpf_board_size.awk).
board-size: $(FIRMWARE)
	@$(ARM_SIZE) $(LIBRARY_OBJ) $(FIRMWARE)
	@awk -f board/cpf_board_size.awk $(BOARD_BUILD)/cpf_board_check.map

board-arm-tools:
	@test -n "$(ARM_CC)" && command -v $(ARM_CC) >/dev/null 2>&1 || { echo "make board:" \
	  "'$(ARM_CC)' not found: install $(ARM_PACKAGES)" >&2; exit 1; }
	@case "$$($(ARM_CC) $(BOARD_CPU) -print-file-name=libm.a)" in /*) ;; *) \
	  echo "make board: $(ARM_CC) has no libm for $(BOARD_CPU): install $(ARM_PACKAGES)" >&2; \
	  exit 1;; esac

board-qemu-tool:
	@test -n "$(QEMU)" && command -v $(QEMU) >/dev/null 2>&1 || { echo "make qemu:" \
	  "'$(QEMU)' not found: install the Debian package qemu-system-arm" \
	  "(apt-get install qemu-system-arm)" >&2; exit 1; }

board-clean:
	rm -rf $(BOARD_BUILD)

clean: board-clean

.PHONY: board qemu icount board-size board-arm-tools board-qemu-tool board-clean
