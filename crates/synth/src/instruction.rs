//! Instruction text in the A2A style: where the robot stands, what it sees, the target,
//! how to get there (naming each turn) and when to stop.

use super::rng::Rng;
use super::scenes::SceneText;

/// Writes the instruction for a route with the given turns (true = left).
pub fn instruction(text: &SceneText, turns: &[bool], rng: &mut Rng) -> String {
    let opening = *rng.pick(&["Now you are standing", "You are standing", "Now you are"]);
    let ask = *rng.pick(&[
        "I need you navigate to",
        "I need you to go to",
        "please help me get to",
    ]);
    let closing = *rng.pick(&[
        "stop when you are very close to the destination",
        "stop right in front of it",
        "stop when you are very close to it",
    ]);
    let side = |left: bool| if left { "left" } else { "right" };
    let mut s = format!(
        "{opening} {}. {}, and {ask} {}",
        text.setting, text.view, text.target
    );
    match turns {
        [] => {
            s.push_str(&format!(
                ", which is at the end of {} in front of you. Please go along {} and {closing}.",
                text.way, text.way
            ));
        }
        [first, rest @ ..] => {
            s.push_str(&format!(
                ". Please go along {}, turn {} {}",
                text.way,
                side(*first),
                text.turn_at
            ));
            for &t in rest {
                s.push_str(&format!(", walk a few more steps, then turn {}", side(t)));
            }
            s.push_str(&format!(
                ", and keep going forward until you reach {}. Please {closing}.",
                text.target
            ));
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn text() -> SceneText {
        SceneText {
            setting: "on the ground of a greenhouse".into(),
            view: "There are lots of blue boxes in your view".into(),
            target: "the blue box with plants planted on it".into(),
            turn_at: "at the end of the aisle".into(),
            way: "the aisle".into(),
        }
    }

    #[test]
    fn names_the_target_and_every_turn() {
        let s = instruction(&text(), &[], &mut Rng::new(1));
        assert!(
            s.contains("the blue box with plants planted on it, which is at the end of the aisle"),
            "{s}"
        );
        let s = instruction(&text(), &[true, false], &mut Rng::new(1));
        assert!(s.contains("turn left at the end of the aisle"), "{s}");
        assert!(s.contains("then turn right"), "{s}");
        assert!(s.ends_with('.'));
    }
}
