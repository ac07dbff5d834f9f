; Pick-and-place with a mobile manipulator (Blocked and Packing), see DOMAINS.md.
; Continuous values (poses, grasps, base confs, trajectories) are certified by the streams in stream.pddl.
(define (domain pick-place)
  (:requirements :strips :equality :negative-preconditions :derived-predicates :action-costs)
  (:predicates
    ; static, certified by streams or given in the initial state
    (Arm ?a) (Graspable ?o) (Stackable ?o ?r) (Type ?o ?t)
    (Pose ?o ?p) (Grasp ?o ?g) (BConf ?q) (AConf ?a ?q) (ATraj ?t) (BTraj ?t)
    (Kin ?a ?o ?p ?g ?q ?t) (BaseMotion ?q1 ?t ?q2) (Supported ?o ?p ?r)
    (CFreePosePose ?o ?p ?o2 ?p2) (CFreeApproachPose ?o ?p ?g ?o2 ?p2) (CFreeTrajPose ?t ?o2 ?p2)
    ; fluents
    (AtPose ?o ?p) (AtGrasp ?a ?o ?g) (HandEmpty ?a) (AtBConf ?q) (AtAConf ?a ?q) (CanMove)
    ; derived
    (On ?o ?r) (Holding ?a ?o) (UnsafePose ?o ?p) (UnsafeApproach ?o ?p ?g) (UnsafeATraj ?t))
  (:functions (total-cost) (Distance ?q1 ?q2))

  ; One base move between manipulations; base paths ignore movable objects.
  (:action move_base
    :parameters (?q1 ?q2 ?t)
    :precondition (and (BaseMotion ?q1 ?t ?q2) (AtBConf ?q1) (CanMove))
    :effect (and (AtBConf ?q2) (not (AtBConf ?q1)) (not (CanMove))
                 (increase (total-cost) (Distance ?q1 ?q2))))

  (:action pick
    :parameters (?a ?o ?p ?g ?q ?t)
    :precondition (and (Kin ?a ?o ?p ?g ?q ?t) (AtPose ?o ?p) (HandEmpty ?a) (AtBConf ?q)
                       (not (UnsafeApproach ?o ?p ?g)) (not (UnsafeATraj ?t)))
    :effect (and (AtGrasp ?a ?o ?g) (CanMove) (not (AtPose ?o ?p)) (not (HandEmpty ?a))
                 (increase (total-cost) 1)))

  (:action place
    :parameters (?a ?o ?p ?g ?q ?t)
    :precondition (and (Kin ?a ?o ?p ?g ?q ?t) (AtGrasp ?a ?o ?g) (AtBConf ?q)
                       (not (UnsafePose ?o ?p)) (not (UnsafeApproach ?o ?p ?g)) (not (UnsafeATraj ?t)))
    :effect (and (AtPose ?o ?p) (HandEmpty ?a) (CanMove) (not (AtGrasp ?a ?o ?g))
                 (increase (total-cost) 1)))

  (:derived (On ?o ?r)
    (exists (?p) (and (Supported ?o ?p ?r) (AtPose ?o ?p))))
  (:derived (Holding ?a ?o)
    (exists (?g) (and (Arm ?a) (Grasp ?o ?g) (AtGrasp ?a ?o ?g))))
  (:derived (UnsafePose ?o ?p)
    (exists (?o2 ?p2) (and (Pose ?o ?p) (Pose ?o2 ?p2) (not (= ?o ?o2))
                           (not (CFreePosePose ?o ?p ?o2 ?p2)) (AtPose ?o2 ?p2))))
  (:derived (UnsafeApproach ?o ?p ?g)
    (exists (?o2 ?p2) (and (Pose ?o ?p) (Grasp ?o ?g) (Pose ?o2 ?p2) (not (= ?o ?o2))
                           (not (CFreeApproachPose ?o ?p ?g ?o2 ?p2)) (AtPose ?o2 ?p2))))
  (:derived (UnsafeATraj ?t)
    (exists (?o2 ?p2) (and (ATraj ?t) (Pose ?o2 ?p2)
                           (not (CFreeTrajPose ?t ?o2 ?p2)) (AtPose ?o2 ?p2))))
)
