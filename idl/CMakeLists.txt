# placeholder: filled in by the idl work
