; Streams of the pick-and-place domain (DOMAINS.md); the Python side is pick_place/streams.py.
(define (stream pick-place)
  (:stream sample-pose
    :inputs (?o ?r)
    :domain (Stackable ?o ?r)
    :outputs (?p)
    :certified (and (Pose ?o ?p) (Supported ?o ?p ?r)))
  (:stream sample-grasp
    :inputs (?o)
    :domain (Graspable ?o)
    :outputs (?g)
    :certified (Grasp ?o ?g))
  (:stream inverse-kinematics
    :inputs (?a ?o ?p ?g)
    :domain (and (Arm ?a) (Pose ?o ?p) (Grasp ?o ?g))
    :outputs (?q ?t)
    :certified (and (BConf ?q) (ATraj ?t) (Kin ?a ?o ?p ?g ?q ?t)))
  (:stream plan-base-motion
    :inputs (?q1 ?q2)
    :domain (and (BConf ?q1) (BConf ?q2))
    :outputs (?t)
    :certified (and (BTraj ?t) (BaseMotion ?q1 ?t ?q2)))
  (:stream test-cfree-pose-pose
    :inputs (?o ?p ?o2 ?p2)
    :domain (and (Pose ?o ?p) (Pose ?o2 ?p2))
    :certified (CFreePosePose ?o ?p ?o2 ?p2))
  (:stream test-cfree-approach-pose
    :inputs (?o ?p ?g ?o2 ?p2)
    :domain (and (Pose ?o ?p) (Grasp ?o ?g) (Pose ?o2 ?p2))
    :certified (CFreeApproachPose ?o ?p ?g ?o2 ?p2))
  (:stream test-cfree-traj-pose
    :inputs (?t ?o2 ?p2)
    :domain (and (ATraj ?t) (Pose ?o2 ?p2))
    :certified (CFreeTrajPose ?t ?o2 ?p2))
  (:function (Distance ?q1 ?q2)
    (and (BConf ?q1) (BConf ?q2)))
)
