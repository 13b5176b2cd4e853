# placeholder: filled in by the behavior work
