; In the style of cave-diving (IPC 2014): declares :numeric-fluents but uses numbers only for total-cost, with
; integer costs, zero-cost actions and a cost from a static function.
(define (domain cave-costs)
  (:requirements :typing :action-costs :numeric-fluents)
  (:types location diver - object)
  (:predicates (at ?d - diver ?l - location) (connected ?a ?b - location) (photo ?l - location)
               (surfaced ?d - diver) (at-surface ?l - location))
  (:functions (total-cost) - number (swim-cost ?a ?b - location) - number)
  (:action swim
    :parameters (?d - diver ?a ?b - location)
    :precondition (and (at ?d ?a) (connected ?a ?b))
    :effect (and (not (at ?d ?a)) (at ?d ?b) (increase (total-cost) (swim-cost ?a ?b))))
  (:action take-photo
    :parameters (?d - diver ?l - location)
    :precondition (at ?d ?l)
    :effect (and (photo ?l) (increase (total-cost) 0)))
  (:action surface
    :parameters (?d - diver ?l - location)
    :precondition (and (at ?d ?l) (at-surface ?l))
    :effect (and (surfaced ?d) (increase (total-cost) 5))))
