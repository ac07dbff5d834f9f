; Driving on a road network: moves cost the road length (numeric facts), refuelling costs a constant.
(define (domain roads-costs)
  (:requirements :strips :action-costs :negative-preconditions)
  (:predicates (at ?l) (road ?from ?to) (fuel-station ?l) (fueled) (visited ?l))
  (:functions (road-length ?from ?to) - number (total-cost) - number)
  (:action drive
    :parameters (?from ?to)
    :precondition (and (at ?from) (road ?from ?to) (fueled))
    :effect (and (at ?to) (not (at ?from)) (visited ?to) (increase (total-cost) (road-length ?from ?to))))
  (:action long-haul
    :parameters (?from ?to)
    :precondition (and (at ?from) (road ?from ?to))
    :effect (and (at ?to) (not (at ?from)) (visited ?to) (increase (total-cost) 50)))
  (:action refuel
    :parameters (?l)
    :precondition (and (at ?l) (fuel-station ?l) (not (fueled)))
    :effect (and (fueled) (increase (total-cost) 2))))
