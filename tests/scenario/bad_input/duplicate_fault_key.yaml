name: dup_fault
faults:
  - {t: 1, kill: body, t: 2}
