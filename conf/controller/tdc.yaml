# @package _global_
# controller=tdc runs tdc alone, in any scenario
controllers: [tdc]
