# eval: the paper's metrics, classifier, one-class SVM and figures -- issue 5.
add_library(posetalk_eval INTERFACE)
