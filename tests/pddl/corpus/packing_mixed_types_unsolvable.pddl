; Unsolvable: the only thing that fits anything is `thing`, and the only box-like name it fits is itself, which
; is an object, not a box. A writer that drops `- object` before `other - box` makes thing a box and the task
; solvable with (pack thing thing).
(define (problem packing-unsolvable)
  (:domain packing)
  (:objects thing - object other - box)
  (:init (loose thing) (fits thing thing))
  (:goal (exists (?b - box) (packed ?b))))
