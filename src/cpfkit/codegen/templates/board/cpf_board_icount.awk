# cpf_board_icount.awk - instructions per cpf_controller() call, from the exec trace
# of qemu-system-arm -singlestep -d exec,nochain (one line per instruction, ending
# in the name of the function it belongs to). A call is what runs after
# cpf_board_begin() returns, up to the call of cpf_board_end(): the argument setup,
# cpf_controller() with the generated code and libm, and the return.
$1 == "Trace" {
  name = $NF
  if (name == "cpf_board_begin") { inside = 1; count = 0; next }
  if (name == "cpf_board_end") {
    if (inside) {
      calls += 1; total += count
      if (calls == 1 || count < least) least = count
      if (count > most) most = count
    }
    inside = 0; next
  }
  if (inside) count += 1
}
END {
  if (calls == 0) { print "icount: no cpf_controller() call in the trace" > "/dev/stderr"; exit 1 }
  printf "instructions per cpf_controller() call: mean %.1f, min %d, max %d over %d calls\n",
    total / calls, least, most, calls
}
