name: no_fault
description: every joint works for the whole episode
faults: []
