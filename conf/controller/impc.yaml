# @package _global_
# controller=impc runs impc alone, in any scenario
controllers: [impc]
