# @package _global_
# controller=tsmc runs tsmc alone, in any scenario
controllers: [tsmc]
