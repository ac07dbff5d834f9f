; Solvable: crate0's box is the constant lid.
(define (problem packing-p1)
  (:domain packing)
  (:objects thing - object crate0 - crate)
  (:init (loose thing) (fits thing lid))
  (:goal (exists (?w - object ?b - box) (and (packed ?b) (not (loose ?w))))))
