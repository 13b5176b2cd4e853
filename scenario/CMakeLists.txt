# placeholder: filled in by the scenario work
