# cpf_board_size.awk - the firmware's code and constants by where they come from, from
# the linker map (only the input sections that --gc-sections kept): the controller
# (cpf_gen.o, cpf.o), the float functions of libm it calls, the rest of the C libraries
# (libc's memcpy and memset; libgcc's software double, which only the harness uses) and
# the check harness with its startup and data.
/^Linker script and memory map/ { kept = 1; next }
!kept { next }
/^ \.(text|rodata|cpf_vectors)/ {
  if (NF >= 4) { add($3, $4) } else { pending = 1 }
  next
}
pending && NF == 3 && $1 ~ /^0x/ { add($2, $3) }
{ pending = 0 }
# The map writes sizes in hexadecimal, which awk does not read as numbers.
function hex(text,    k, digit, value) {
  value = 0
  for (k = 3; k <= length(text); ++k) {
    digit = index("0123456789abcdef", tolower(substr(text, k, 1))) - 1
    value = value * 16 + digit
  }
  return value
}
function add(text, file,    size) {
  pending = 0
  size = hex(text)
  if (file ~ /cpf_gen\.o$|\/cpf\.o$/) controller += size
  else if (file ~ /libm\.a\(/) libm += size
  else if (file ~ /\.a\(/ || file ~ /\.a$/) libraries += size
  else if (file ~ /cpf_check_data\.o$/) data += size
  else harness += size
}
END {
  printf "controller (cpf_gen.o, cpf.o): %d bytes of code and constants\n", controller
  printf "libm (what the controller calls): %d bytes\n", libm
  printf "libc and libgcc (memcpy, memset; the harness's software double): %d bytes\n",
    libraries
  printf "check harness and startup: %d bytes, and its inputs and references: %d bytes\n",
    harness, data
}
