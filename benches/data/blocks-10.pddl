; Ten blocks for benches/compiler.sh: two towers and four blocks on the table; the goal
; rebuilds them as one tower of six and one of four.
(define (problem blocks-10)
  (:domain blocks)
  (:objects a b c d e f g h i j)
  (:init (handempty)
    (ontable a) (on b a) (on c b) (clear c)
    (ontable d) (on e d) (clear e)
    (ontable f) (clear f) (ontable g) (clear g) (ontable h) (clear h)
    (ontable i) (on j i) (clear j))
  (:goal (and (on a b) (on b c) (on c d) (on d e) (on e f) (on g h) (on h i) (on i j))))
