// placeholder: regenerate
